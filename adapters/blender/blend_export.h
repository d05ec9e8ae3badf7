// A .blend scene in the built-in engine's subset of POV-Ray's language (which POV-Ray reads too),
// written by our own export script inside Blender, so that `compare` can give a Blender scene to
// POV-Ray and the built-in engine too.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace dispatcher {

struct BlendExport {
  std::filesystem::path blend;
  std::filesystem::path dir;  // where NAME.pov, NAME.notes.txt, NAME.settings.txt and the log go
  std::string name;
  int width = 320, height = 240;
  bool trust_scene = false;  // let the .blend run its own scripts
};

struct ExportedScene {
  std::filesystem::path pov;
  std::vector<std::string> notes;  // what the export could not carry, one thing each
};

// Runs `blender` on the export script (blend_to_scene.py). Throws Error quoting Blender.
ExportedScene export_blend_to_pov(const BlendExport& request);

// The render settings of the scene that the built-in engine has too, as the export wrote them
// into DIR/NAME.settings.txt: `KEY=VALUE` job settings, one a line (none if there is no file).
std::vector<std::string> exported_settings(const std::filesystem::path& dir,
                                           const std::string& name);

}  // namespace dispatcher
