#include "adapters/blender/blend_export.h"

#include "adapters/engine.h"
#include "adapters/process/process.h"

#include <fmt/format.h>

#include <fstream>
#include <string>
#include <vector>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

fs::path export_script() {
  std::vector<fs::path> candidates;
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec)
    candidates.push_back(exe.parent_path().parent_path() / "share/dispatcher/blend_to_scene.py");
  candidates.push_back(DISPATCHER_EXPORT_SCRIPT_SOURCE);
  candidates.push_back(DISPATCHER_EXPORT_SCRIPT_INSTALLED);
  for (auto& c : candidates)
    if (fs::is_regular_file(c)) return c;
  return {};
}

// The notes and settings files: one thing a line.
std::vector<std::string> read_lines(const fs::path& file) {
  std::vector<std::string> notes;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) notes.push_back(line);
  return notes;
}

}  // namespace

ExportedScene export_blend_to_pov(const BlendExport& r) {
  if (find_on_path("blender").empty())
    throw Error("exporting " + r.blend.string() + " to POV-Ray needs 'blender' on PATH");
  fs::path script = export_script();
  if (script.empty()) throw Error("the export script blend_to_scene.py was not found");
  fs::path dir = fs::absolute(r.dir);
  fs::path pov = dir / (r.name + ".pov");
  fs::path notes = dir / (r.name + ".notes.txt");
  fs::path log = dir / (r.name + ".export.log");
  std::error_code ec;
  fs::remove(pov, ec);
  fs::remove(notes, ec);
  ProcessSpec spec;
  // Blender resolves relative paths against $PWD: give it absolute ones.
  spec.argv = {"blender",
               "-b",
               "-noaudio",
               r.trust_scene ? "-y" : "-Y",
               fs::absolute(r.blend).string(),
               "--python",
               script.string(),
               "--python-exit-code",
               "3",
               "--",
               dir.string() + "/",
               r.name,
               std::to_string(r.width),
               std::to_string(r.height)};
  spec.cwd = dir;
  spec.stdout_file = log;
  spec.stderr_file = log;
  Process blender(spec);
  auto status = blender.wait(600);
  if (!status)
    throw Error(r.blend.string() +
                ": the POV-Ray export did not finish in 600 s (log: " + log.string() + ")");
  if (*status != 0 || !fs::is_regular_file(pov))
    throw Error(fmt::format("{}: the POV-Ray export failed (blender exit {}): {}", r.blend.string(),
                            *status, tail_of_file(log, 6)));
  return {pov, read_lines(notes)};
}

std::vector<std::string> exported_settings(const fs::path& dir, const std::string& name) {
  return read_lines(dir / (name + ".settings.txt"));
}

}  // namespace dispatcher
