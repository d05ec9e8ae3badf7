#include "adapters/blender/exr_tile.h"

#include "adapters/engine.h"
#include "dispatcher/core/image_read.h"

#include <fmt/format.h>

#include <algorithm>

namespace dispatcher::blender {

std::vector<float> read_rgba_tile(const std::filesystem::path& file, int width, int height) {
  DecodedImage all;
  try {
    all = read_image(file);
  } catch (const Error& e) {
    throw Error(std::string("blender: cannot read the tile it wrote: ") + e.what());
  }
  if (all.width != width || all.height != height)
    throw Error(fmt::format("blender: the tile is {}x{}, expected {}x{}", all.width, all.height,
                            width, height));
  // EXR stores channels by name (Blender writes A, B, G, R): pick them by name.
  const auto& names = all.channel_names;
  auto index = [&](const char* n) {
    auto it = std::find(names.begin(), names.end(), n);
    return it == names.end() ? -1 : int(it - names.begin());
  };
  const int rgba[4] = {index("R"), index("G"), index("B"), index("A")};
  for (int c = 0; c < 3; ++c)
    if (rgba[c] < 0)
      throw Error("blender: the tile " + file.string() + " has no R, G and B channels");
  std::vector<float> out(size_t(width) * height * 4);
  for (size_t p = 0; p < size_t(width) * height; ++p)
    for (int c = 0; c < 4; ++c)
      out[p * 4 + c] = rgba[c] < 0 ? 1.f : all.pixels[p * all.channels + rgba[c]];
  return out;
}

}  // namespace dispatcher::blender
