// A .blend scene in POV-Ray's language, through Blender's bundled render_povray add-on, so that
// `compare` can give a Blender scene to POV-Ray and the built-in engine too.
#pragma once

#include <filesystem>

namespace dispatcher {

struct BlendExport {
  std::filesystem::path blend;
  std::filesystem::path dir;  // where NAME.pov (and Blender's log of it) go
  std::string name;
  int width = 320, height = 240;
  bool radiosity = true;     // false: switched off in the exporter
  bool trust_scene = false;  // let the .blend run its own scripts
};

// Runs `blender` on the export script; returns the .pov's path. Throws Error quoting Blender.
std::filesystem::path export_blend_to_pov(const BlendExport& request);

}  // namespace dispatcher
