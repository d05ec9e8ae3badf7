#include "adapters/povray/scene_scan.h"

#include "adapters/builtin/sdl/tokenizer.h"
#include "dispatcher/core/errors.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>
#include <utility>

namespace dispatcher::povray {
namespace fs = std::filesystem;
using builtin::TokenKind;

namespace {

constexpr int kMaxFiles = 256;  // a scene that includes more is scanned that far

void scan_file(const fs::path& file, const fs::path& scene_dir, const fs::path& library,
               SceneScan& scan) {
  if (int(scan.files.size()) >= kMaxFiles) return;
  for (auto& seen : scan.files)
    if (seen == file) return;
  std::ifstream in(file, std::ios::binary);
  if (!in) return;
  scan.files.push_back(file);
  std::stringstream text;
  text << in.rdbuf();
  builtin::Tokenizer tokens(file.string(), text.str());
  bool include = false;
  try {
    for (auto t = tokens.next(); t.kind != TokenKind::End; t = tokens.next()) {
      if (t.kind == TokenKind::Word) scan.words.insert(t.text);
      if (include && t.kind == TokenKind::String) {
        // POV-Ray looks in the including scene's directory first, then in its library.
        for (const fs::path& dir : {scene_dir, library}) {
          std::error_code ec;
          if (fs::is_regular_file(dir / t.text, ec)) {
            scan_file((dir / t.text).lexically_normal(), scene_dir, library, scan);
            break;
          }
        }
      }
      include = t.kind == TokenKind::Directive && t.text == "include";
    }
  } catch (const Error&) {
    // Text the tokenizer does not know (POV-Ray may still parse it): keep what was read.
  }
}

}  // namespace

SceneScan scan_scene(const fs::path& scene, const fs::path& library) {
  SceneScan scan;
  const fs::path file = fs::absolute(scene).lexically_normal();
  scan_file(file, file.parent_path(), library, scan);
  return scan;
}

std::vector<std::string> split_notes(const SceneScan& scan, int threads) {
  // What POV-Ray 3.7 computes from random numbers drawn in the order it renders pixels in,
  // so that the same pixel comes out otherwise when the frame is cut differently (measured on
  // its example scenes: its own +WT1 and +WT2 renders differ too).
  struct Feature {
    const char* word;
    const char* also;  // a second word the feature needs, or nullptr
    const char* what;
  };
  static const Feature kOrderDependent[] = {
      {"crand", nullptr, "crand (a finish's random graininess)"},
      {"subsurface", nullptr, "subsurface (subsurface light transport, sampled at random)"},
      {"area_light", "jitter", "an area_light with jitter (its samples moved at random)"},
  };
  std::vector<std::string> notes;
  for (const auto& f : kOrderDependent)
    if (scan.has(f.word) && (!f.also || scan.has(f.also)))
      notes.push_back(fmt::format(
          "povray: the scene uses {}: POV-Ray draws its random numbers in the order it renders "
          "pixels, which depends on the region and the threads (its own +WT1 and +WT2 renders "
          "differ), so no split of the frame is bit-identical to one render",
          f.what));
  // What POV-Ray computes on several threads at once, differently from run to run (measured:
  // two +WT2 renders differ, two +WT1 renders and their splits do not).
  static const std::pair<const char*, const char*> kThreaded[] = {
      {"photons", "POV-Ray's photon map, shot on every thread, differs"},
      {"radiosity", "POV-Ray's radiosity samples, gathered on every thread, differ"},
  };
  if (threads > 1)
    for (const auto& [word, what] : kThreaded)
      if (scan.has(word))
        notes.push_back(fmt::format(
            "povray: {} with {} threads per bucket: {} from run to run (its own +WT2 "
            "renders differ from each other), so the frame is not reproducible; --threads 1 "
            "makes it so",
            word, threads, what));
  return notes;
}

}  // namespace dispatcher::povray
