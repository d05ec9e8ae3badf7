// Images read into float pixels. PNG without alpha (libpng) and OpenEXR (the OpenEXR library) are
// read here; every other file (JPEG, TIFF, TGA, HDR, a PNG with alpha, whose colour OpenImageIO
// premultiplies in its own way) through the OpenImageIO module (oiio_module.h), which a worker
// rank then loads. The values are those OpenImageIO gives for the same file.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace dispatcher {

// The most pixels an image may have to be read (a larger one is refused, not allocated).
constexpr long long kMaxImagePixels = 64LL * 1024 * 1024;

struct DecodedImage {
  int width = 0, height = 0, channels = 0;
  std::vector<float> pixels;               // row-major from the top row, `channels` per pixel
  std::vector<std::string> channel_names;  // R, G, B, A first, in that order, where present
  bool float_file = false;                 // floats in the file (EXR, HDR): linear values
};

// Integers become v x (1 / (2^bits - 1)), as OpenImageIO converts them. Throws Error naming
// the file and what is wrong with it.
DecodedImage read_image(const std::filesystem::path& path);

// The reader of the OpenImageIO module, for the formats read_image leaves to it.
DecodedImage read_image_with_oiio(const std::filesystem::path& path);

}  // namespace dispatcher
