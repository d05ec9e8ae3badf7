#include "dispatcher/compare/metrics.h"

#include "adapters/engine.h"
#include "dispatcher/core/image_read.h"
#include "dispatcher/run/film.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace dispatcher {
namespace fs = std::filesystem;

DisplayImage read_display_image(const fs::path& path) {
  const DecodedImage file = read_image(path);
  if (file.channels < 3)
    throw Error(fmt::format("{}: expected an RGB image, it has {} channel(s)", path.string(),
                            file.channels));
  DisplayImage img;
  img.width = file.width, img.height = file.height;
  img.rgb.resize(size_t(img.width) * img.height * 3);
  for (size_t p = 0; p < size_t(img.width) * img.height; ++p)
    for (int c = 0; c < 3; ++c) {
      const float v = file.pixels[p * file.channels + c];
      img.rgb[p * 3 + c] = file.float_file ? srgb_encode(v) : std::clamp(v, 0.f, 1.f);
    }
  return img;
}

ImageMetrics compare_images(const DisplayImage& image, const DisplayImage& reference) {
  if (image.width != reference.width || image.height != reference.height)
    throw Error(fmt::format("cannot compare a {}x{} image with a {}x{} reference", image.width,
                            image.height, reference.width, reference.height));
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf a(spec, const_cast<float*>(image.rgb.data()));
  OIIO::ImageBuf b(spec, const_cast<float*>(reference.rgb.data()));
  // Its `error` flag means "some pixel beyond failthresh", not a failure of the comparison.
  auto r = OIIO::ImageBufAlgo::compare(a, b, 4.f / 255, 1.f / 255);
  ImageMetrics m;
  m.rmse = r.rms_error;
  m.psnr = r.rms_error > 0 ? r.PSNR : std::numeric_limits<double>::infinity();
  m.worst = r.maxerror;
  m.worst_x = r.maxx, m.worst_y = r.maxy;

  // A small slack: 8-bit values read as floats differ by a hair more than k/255.
  const double slack = 1e-6;
  double rel = 0;
  size_t over_1 = 0, over_4 = 0;
  const size_t pixels = size_t(image.width) * image.height;
  for (size_t p = 0; p < pixels; ++p) {
    double most = 0;
    for (int c = 0; c < 3; ++c) {
      double x = image.rgb[p * 3 + c], ref = reference.rgb[p * 3 + c];
      rel += (x - ref) * (x - ref) / (ref * ref + 0.01);
      most = std::max(most, std::abs(x - ref));
    }
    over_1 += most > 1.0 / 255 + slack;
    over_4 += most > 4.0 / 255 + slack;
  }
  m.rel_mse = pixels ? rel / double(pixels * 3) : 0;
  m.over_1 = pixels ? double(over_1) / double(pixels) : 0;
  m.over_4 = pixels ? double(over_4) / double(pixels) : 0;
  return m;
}

std::vector<float> heat_map(const DisplayImage& image, const DisplayImage& reference,
                            float full_scale) {
  std::vector<float> out(image.rgb.size(), 0.f);
  if (image.rgb.size() != reference.rgb.size()) return out;
  for (size_t p = 0; p < out.size() / 3; ++p) {
    float most = 0;
    for (int c = 0; c < 3; ++c)
      most = std::max(most, std::abs(image.rgb[p * 3 + c] - reference.rgb[p * 3 + c]));
    float t = std::clamp(most / full_scale, 0.f, 1.f) * 3.f;  // black -> red -> yellow -> white
    out[p * 3 + 0] = std::min(t, 1.f);
    out[p * 3 + 1] = std::clamp(t - 1.f, 0.f, 1.f);
    out[p * 3 + 2] = std::clamp(t - 2.f, 0.f, 1.f);
  }
  return out;
}

}  // namespace dispatcher
