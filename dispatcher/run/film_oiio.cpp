// write_image's OpenImageIO side (film.h): TIFF, EXR, PNG with alpha or colour management.
#include "dispatcher/core/files.h"
#include "dispatcher/run/display.h"
#include "dispatcher/run/film.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>

namespace fs = std::filesystem;
using namespace dispatcher;

extern "C" void dispatcher_write_image_with_oiio(const fs::path& path, int width, int height,
                                                 int channels, const std::vector<float>& pixels,
                                                 int bit_depth, Encoding encoding,
                                                 const DisplayTransform* display) {
  using namespace OIIO;
  std::string ext = lower_extension(path);
  bool is_float = ext == ".exr";
  TypeDesc type =
      is_float ? TypeDesc::FLOAT : (bit_depth == 16 ? TypeDesc::UINT16 : TypeDesc::UINT8);
  ImageSpec spec(width, height, channels, type);
  if (channels == 4) spec.alpha_channel = 3;
  std::vector<float> data = pixels;
  // Through the scene's view transform: integers as Blender writes them, passed unchanged.
  std::vector<std::uint16_t> encoded;
  const bool managed = !is_float && encoding == Encoding::Linear && display;
  if (managed) {
    EncodedImage img = encode_display(*display, width, height, channels, pixels,
                                      bit_depth == 16 ? 16 : 8, ext == ".tif" || ext == ".tiff");
    encoded = std::move(img.values);
    // OIIO would otherwise divide the colour by alpha (PNG) or mark it associated (TIFF).
    if (channels == 4 && !img.associated_alpha) spec.attribute("oiio:UnassociatedAlpha", 1);
  } else if (!is_float && encoding == Encoding::Linear) {
    for (size_t i = 0; i < data.size(); ++i)
      data[i] =
          (channels == 4 && i % 4 == 3) ? std::clamp(data[i], 0.f, 1.f) : srgb_encode(data[i]);
  }
  if (!is_float) {
    spec.attribute("oiio:ColorSpace", "sRGB");
  } else {
    spec.attribute("oiio:ColorSpace", "Linear");
    spec.attribute("compression", "zip");
  }
  write_atomically(path, [&](const fs::path& tmp) {
    auto out = ImageOutput::create(tmp.string());
    if (!out) throw Error(path.string() + ": cannot write this format: " + OIIO::geterror());
    // Float -> integer conversion in OIIO rounds to nearest, which is what we want.
    bool ok = out->open(tmp.string(), spec);
    if (ok && managed && bit_depth == 16)
      ok = out->write_image(TypeDesc::UINT16, encoded.data());
    else if (ok && managed) {
      std::vector<std::uint8_t> bytes(encoded.begin(), encoded.end());
      ok = out->write_image(TypeDesc::UINT8, bytes.data());
    } else if (ok) {
      ok = out->write_image(TypeDesc::FLOAT, data.data());
    }
    ok = ok && out->close();
    if (!ok) throw Error(path.string() + ": writing the image failed: " + out->geterror());
  });
}
