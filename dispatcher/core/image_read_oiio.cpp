// The OpenImageIO module's reader (image_read.h): any format OpenImageIO knows.
#include "dispatcher/core/errors.h"
#include "dispatcher/core/image_read.h"

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

extern "C" dispatcher::DecodedImage dispatcher_read_image_with_oiio(
    const std::filesystem::path& path) {
  using dispatcher::Error;
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) throw Error(path.string() + ": cannot read the image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels < 1 ||
      static_cast<long long>(spec.width) * spec.height > dispatcher::kMaxImagePixels)
    throw Error(fmt::format("{}: an image of {}x{} pixels and {} channel(s) cannot be read",
                            path.string(), spec.width, spec.height, spec.nchannels));
  dispatcher::DecodedImage img;
  img.width = spec.width, img.height = spec.height, img.channels = spec.nchannels;
  img.channel_names = spec.channelnames;
  img.float_file = spec.format.is_floating_point();
  img.pixels.resize(size_t(img.width) * img.height * img.channels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data()))
    throw Error(path.string() + ": cannot read the image: " + in->geterror());
  return img;
}
