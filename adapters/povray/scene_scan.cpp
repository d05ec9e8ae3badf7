#include "adapters/povray/scene_scan.h"

#include "adapters/builtin/sdl/tokenizer.h"
#include "dispatcher/core/errors.h"

#include <fmt/format.h>

#include <fstream>
#include <map>
#include <sstream>
#include <utility>

namespace dispatcher::povray {
namespace fs = std::filesystem;
using builtin::TokenKind;

namespace {

constexpr int kMaxFiles = 256;  // a scene that includes more is scanned that far

// The words of every file read: those outside any declaration, and those of each declared
// identifier or macro (an include library declares many textures a scene never uses).
struct Words {
  std::set<std::string> used;
  std::map<std::string, std::set<std::string>> declared;
};

void scan_file(const fs::path& file, const fs::path& scene_dir, const fs::path& library,
               SceneScan& scan, Words& words) {
  if (int(scan.files.size()) >= kMaxFiles) return;
  for (auto& seen : scan.files)
    if (seen == file) return;
  std::ifstream in(file, std::ios::binary);
  if (!in) return;
  scan.files.push_back(file);
  std::stringstream text;
  text << in.rdbuf();
  builtin::Tokenizer tokens(file.string(), text.str());
  std::string directive;                      // the directive just read
  std::set<std::string>* into = &words.used;  // a declaration's words, or the file's own
  bool in_macro = false;
  int depth = 0;  // of braces, inside a declaration
  try {
    for (auto t = tokens.next(); t.kind != TokenKind::End; t = tokens.next()) {
      if (t.kind == TokenKind::Directive) {
        directive = t.text;
        // A macro runs to the next #end (what follows an #end inside it is counted as used:
        // noting too much rather than too little); its #locals stay in it.
        if (directive == "end" || directive == "include" || directive == "macro" ||
            (directive == "declare" && !in_macro)) {
          into = &words.used;
          in_macro = false;
        }
        continue;
      }
      const bool names = t.kind == TokenKind::Word &&
                         (directive == "macro" || (directive == "declare" && !in_macro) ||
                          (directive == "local" && !in_macro));
      if (names) {
        into = &words.declared[t.text];
        in_macro = directive == "macro";
        depth = 0;
      } else if (t.kind == TokenKind::Word) {
        into->insert(t.text);
      } else if (t.kind == TokenKind::Symbol && into != &words.used && !in_macro) {
        // A declaration ends with its value: the closing brace or the semicolon.
        depth += t.text == "{" ? 1 : t.text == "}" ? -1 : 0;
        if ((t.text == "}" && depth <= 0) || (t.text == ";" && depth <= 0)) into = &words.used;
      }
      if (directive == "include" && t.kind == TokenKind::String)
        // POV-Ray looks in the including scene's directory first, then in its library.
        for (const fs::path& dir : {scene_dir, library}) {
          std::error_code ec;
          if (fs::is_regular_file(dir / t.text, ec)) {
            scan_file((dir / t.text).lexically_normal(), scene_dir, library, scan, words);
            break;
          }
        }
      directive.clear();
    }
  } catch (const Error&) {
    // Text the tokenizer does not know (POV-Ray may still parse it): keep what was read.
  }
}

}  // namespace

SceneScan scan_scene(const fs::path& scene, const fs::path& library) {
  SceneScan scan;
  Words words;
  const fs::path file = fs::absolute(scene).lexically_normal();
  scan_file(file, file.parent_path(), library, scan, words);
  // The words used, and those of every declaration they name, and of those they name...
  std::vector<std::string> todo(words.used.begin(), words.used.end());
  while (!todo.empty()) {
    std::string word = todo.back();
    todo.pop_back();
    scan.words.insert(word);
    if (auto it = words.declared.find(word); it != words.declared.end())
      for (const auto& w : it->second)
        if (!scan.words.count(w)) todo.push_back(w);
  }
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
      // interior/rainbow1.pov at 160x120: +WT1 and +WT2 differ in 4.1 % of pixels, identical
      // without its jitter
      {"rainbow", "jitter", "a rainbow with jitter (its colours moved at random)"},
  };
  std::vector<std::string> notes;
  for (const auto& f : kOrderDependent)
    if (scan.has(f.word) && (!f.also || scan.has(f.also)))
      notes.push_back(fmt::format(
          "povray: the scene uses {}: POV-Ray draws its random numbers in the order it renders "
          "pixels, which depends on the region and the threads (its own +WT1 and +WT2 renders "
          "differ), so no split of the frame is bit-identical to one render",
          f.what));
  // A julia_fractal's normal comes from the iteration buffer its thread keeps, read to the full
  // max_iteration although the last iteration at the hit may stop sooner (the point escaped):
  // the rest is left from earlier rays. Measured on objects/fractal1.pov at 160x120, +AM1 +WT1:
  // one pixel of one 32 px region of 20 differs by 2/255 from the whole-frame render.
  if (scan.has("julia_fractal"))
    notes.push_back(
        "povray: the scene uses a julia_fractal: POV-Ray computes its normals from an iteration "
        "buffer that keeps values from earlier rays of the same thread, so a pixel can depend on "
        "the pixels rendered before it, and a split of the frame can differ from one render in "
        "a few pixels");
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
