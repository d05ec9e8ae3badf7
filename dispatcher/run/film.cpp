#include "dispatcher/run/film.h"

#include "dispatcher/core/files.h"
#include "dispatcher/run/display.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace dispatcher {
namespace fs = std::filesystem;

Film::Film(int width, int height, int channels, const std::vector<Bucket>& buckets,
           const std::vector<int>& keep_prefixes)
    : width_(width),
      height_(height),
      channels_(channels),
      sum_(size_t(width) * height * channels, 0.0),
      weight_(size_t(width) * height, 0),
      remaining_(int(buckets.size())) {
  for (int k : keep_prefixes) prefixes_[k].assign(sum_.size(), 0.f);
  std::map<std::tuple<int, int, int, int>, size_t> by_rect;
  for (auto& b : buckets) {
    auto key = std::make_tuple(b.rect.x0, b.rect.y0, b.rect.x1, b.rect.y1);
    auto [it, fresh] = by_rect.emplace(key, groups_.size());
    if (fresh) groups_.push_back(Group{b.rect, {}, 0, {}});
    groups_[it->second].order.push_back(b.id);
    group_of_[b.id] = it->second;
  }
  std::map<int, int> begin_of;
  for (auto& b : buckets) begin_of[b.id] = b.sample_begin;
  for (auto& g : groups_)
    std::stable_sort(g.order.begin(), g.order.end(),
                     [&](int a, int b) { return begin_of[a] < begin_of[b]; });
}

void Film::add(const Tile& tile) {
  auto it = group_of_.find(tile.bucket.id);
  if (it == group_of_.end())
    throw Error(fmt::format("internal: bucket {} is not of this frame", tile.bucket.id));
  if (tile.channels != channels_ ||
      tile.pixels.size() != size_t(tile.bucket.rect.area()) * channels_)
    throw Error(fmt::format("bucket {}: tile has the wrong size", tile.bucket.id));
  if (remaining_ == int(group_of_.size())) encoding_ = tile.encoding;
  if (tile.encoding != encoding_)
    throw Error(fmt::format("bucket {}: tile encoding differs from the frame's", tile.bucket.id));
  Group& g = groups_[it->second];
  g.waiting.emplace(tile.bucket.id, tile);
  while (g.next < g.order.size()) {
    auto w = g.waiting.find(g.order[g.next]);
    if (w == g.waiting.end()) break;
    fold(w->second, g);
    g.waiting.erase(w);
    ++g.next;
    --remaining_;
  }
}

void Film::fold(const Tile& t, Group& g) {
  const Rect& r = t.bucket.rect;
  const double n = t.bucket.samples();
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x) {
      size_t p = size_t(y) * width_ + x;
      size_t q = size_t(y - r.y0) * r.width() + (x - r.x0);
      for (int c = 0; c < channels_; ++c)
        sum_[p * channels_ + c] += double(t.pixels[q * channels_ + c]) * n;
      weight_[p] += t.bucket.samples();
    }
  g.folded_samples += t.bucket.samples();
  auto kept = prefixes_.find(g.folded_samples);
  if (kept == prefixes_.end()) return;
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x) {
      size_t p = size_t(y) * width_ + x;
      for (int c = 0; c < channels_; ++c)
        kept->second[p * channels_ + c] = float(sum_[p * channels_ + c] / double(weight_[p]));
    }
}

const std::vector<float>& Film::prefix_pixels(int samples) const {
  auto it = prefixes_.find(samples);
  if (it == prefixes_.end())
    throw Error(fmt::format("internal: the film kept no image at {} samples", samples));
  return it->second;
}

std::vector<float> Film::pixels() const {
  std::vector<float> out(sum_.size(), 0.f);
  for (size_t p = 0; p < weight_.size(); ++p)
    if (weight_[p] > 0)
      for (int c = 0; c < channels_; ++c)
        out[p * channels_ + c] = float(sum_[p * channels_ + c] / double(weight_[p]));
  return out;
}

float srgb_encode(float v) {
  if (!(v > 0.f)) return 0.f;  // also NaN
  if (v >= 1.f) return 1.f;
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.f / 2.4f) - 0.055f;
}

std::string png_bytes(int width, int height, const std::vector<unsigned char>& rgb) {
  OIIO::Filesystem::IOVecOutput out;
  auto png = OIIO::ImageOutput::create("png");
  OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("png:compressionLevel", 3);  // fast: the live page asks a few times a second
  if (!png || !png->set_ioproxy(&out) || !png->open("page.png", spec) ||
      !png->write_image(OIIO::TypeDesc::UINT8, rgb.data()) || !png->close())
    throw Error("cannot encode a PNG for the page: " + OIIO::geterror());
  return std::string(out.buffer().begin(), out.buffer().end());
}

void write_image(const fs::path& path, int width, int height, int channels,
                 const std::vector<float>& pixels, int bit_depth, Encoding encoding,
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

}  // namespace dispatcher
