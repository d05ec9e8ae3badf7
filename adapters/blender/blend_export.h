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
  std::filesystem::path dir;  // where NAME.pov, NAME.notes.txt and Blender's log go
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

}  // namespace dispatcher
