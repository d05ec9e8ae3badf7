#include "adapters/blender/exr_tile.h"

#include "adapters/engine.h"

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include <algorithm>

namespace dispatcher::blender {

std::vector<float> read_rgba_tile(const std::filesystem::path& file, int width, int height) {
  auto in = OIIO::ImageInput::open(file.string());
  if (!in)
    throw Error("blender: cannot read the tile it wrote (" + file.string() +
                "): " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width != width || spec.height != height)
    throw Error(fmt::format("blender: the tile is {}x{}, expected {}x{}", spec.width, spec.height,
                            width, height));
  // EXR stores channels by name (Blender writes A, B, G, R): pick them by name.
  const auto& names = spec.channelnames;
  auto index = [&](const char* n) {
    auto it = std::find(names.begin(), names.end(), n);
    return it == names.end() ? -1 : int(it - names.begin());
  };
  const int rgba[4] = {index("R"), index("G"), index("B"), index("A")};
  for (int c = 0; c < 3; ++c)
    if (rgba[c] < 0)
      throw Error("blender: the tile " + file.string() + " has no R, G and B channels");

  std::vector<float> all(size_t(width) * height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, all.data()))
    throw Error("blender: cannot read the tile " + file.string() + ": " + in->geterror());
  std::vector<float> out(size_t(width) * height * 4);
  for (size_t p = 0; p < size_t(width) * height; ++p)
    for (int c = 0; c < 4; ++c)
      out[p * 4 + c] = rgba[c] < 0 ? 1.f : all[p * spec.nchannels + rgba[c]];
  return out;
}

}  // namespace dispatcher::blender
