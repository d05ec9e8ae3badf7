#include "dispatcher/run/film.h"

#include "dispatcher/core/files.h"
#include "dispatcher/core/oiio_module.h"

#include <fmt/format.h>

#include <png.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <string>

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

namespace {

// A film value as an integer of `max` (255 or 65535): the nearest, halves away from zero, as
// OpenImageIO converts floats to integers in groups of four (`simd::round`); clamped, NaN to 0.
// (Its few leftover values it rounds up from v x max + 0.5, which differs just below a half
// step: tests/run/film_test.cpp compares the two writers.)
std::uint16_t to_integer(float v, float max) {
  const float s = std::round(v * max);
  if (!(s > 0.f)) return 0;
  return static_cast<std::uint16_t>(std::min(s, max));
}

struct PngWriter {
  png_structp png = nullptr;
  png_infop info = nullptr;
  std::string message, warnings;  // libpng says what it found wrong in its warnings
  std::string* memory = nullptr;  // the bytes go here, or to a file
  ~PngWriter() { png_destroy_write_struct(&png, info ? &info : nullptr); }
};

void png_write_failed(png_structp png, png_const_charp message) {
  static_cast<PngWriter*>(png_get_error_ptr(png))->message = message;
  png_longjmp(png, 1);
}
void png_write_warned(png_structp png, png_const_charp message) {
  std::string& w = static_cast<PngWriter*>(png_get_error_ptr(png))->warnings;
  w += (w.empty() ? "" : "; ") + std::string(message);
}
void png_to_memory(png_structp png, png_bytep data, png_size_t size) {
  static_cast<PngWriter*>(png_get_io_ptr(png))->memory->append(reinterpret_cast<char*>(data), size);
}
void png_flush_memory(png_structp) {}

// libpng's calls for the image in `rows`; false when libpng refused (w.message says why). Kept
// apart so that nothing but these calls lies between setjmp and libpng's longjmp.
bool write_rows(PngWriter& w, int width, int height, int bits, png_bytep* rows, int level,
                std::FILE* file) {
  if (setjmp(png_jmpbuf(w.png))) return false;
  if (w.memory) {
    png_set_write_fn(w.png, &w, png_to_memory, png_flush_memory);
  } else {
    png_init_io(w.png, file);
  }
  png_set_compression_level(w.png, level);
  png_set_IHDR(w.png, w.info, png_uint_32(width), png_uint_32(height), bits, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_sRGB_gAMA_and_cHRM(w.png, w.info, PNG_sRGB_INTENT_ABSOLUTE);
  png_write_info(w.png, w.info);
  png_write_image(w.png, rows);
  png_write_end(w.png, nullptr);
  return true;
}

// Integers of `bits` (8 or 16), RGB, rows from the top, as a PNG marked sRGB (sRGB, gAMA and
// cHRM chunks, as OpenImageIO marks its sRGB files): to `file`, or to `memory` when that is
// given. Throws Error saying what libpng refused.
void encode_png(int width, int height, int bits, const std::vector<std::uint16_t>& values,
                int level, std::FILE* file, std::string* memory, const std::string& what) {
  if (width < 0 || height < 0 || values.size() != size_t(width) * height * 3)
    throw Error(fmt::format("internal: {}: {} values for a {}x{} RGB image", what, values.size(),
                            width, height));
  const size_t stride = size_t(width) * 3 * (bits / 8);
  std::vector<png_byte> bytes(stride * size_t(height));
  for (size_t i = 0; i < values.size(); ++i) {
    if (bits == 16) {
      bytes[2 * i] = png_byte(values[i] >> 8);  // PNG is big-endian
      bytes[2 * i + 1] = png_byte(values[i] & 0xff);
    } else {
      bytes[i] = png_byte(values[i]);
    }
  }
  std::vector<png_bytep> rows(static_cast<size_t>(height));
  for (int y = 0; y < height; ++y) rows[size_t(y)] = bytes.data() + stride * size_t(y);
  PngWriter w;
  w.memory = memory;
  w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &w, png_write_failed, png_write_warned);
  if (w.png) w.info = png_create_info_struct(w.png);
  if (!w.png || !w.info) throw Error(what + ": cannot encode the PNG: out of memory");
  if (!write_rows(w, width, height, bits, rows.data(), level, file))
    throw Error(what + ": cannot encode the PNG: " + w.message +
                (w.warnings.empty() ? "" : " (" + w.warnings + ")"));
}

// PNG of RGB pixels, the case write_image writes itself.
void write_png(const fs::path& path, int width, int height, const std::vector<float>& pixels,
               int bit_depth, Encoding encoding) {
  const int bits = bit_depth == 16 ? 16 : 8;
  const float max = bits == 16 ? 65535.f : 255.f;
  std::vector<std::uint16_t> values(pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i)
    values[i] = to_integer(encoding == Encoding::Linear ? srgb_encode(pixels[i]) : pixels[i], max);
  write_atomically(path, [&](const fs::path& tmp) {
    std::FILE* file = std::fopen(tmp.c_str(), "wb");
    if (!file) throw Error(path.string() + ": cannot write the image: " + std::strerror(errno));
    try {
      encode_png(width, height, bits, values, 6, file, nullptr, path.string());
    } catch (...) {
      std::fclose(file);
      throw;
    }
    const bool failed = std::ferror(file) != 0;
    if (std::fclose(file) != 0 || failed)
      throw Error(path.string() + ": writing the image failed (disk full?)");
  });
}

}  // namespace

std::string png_bytes(int width, int height, const std::vector<unsigned char>& rgb) {
  std::string out;
  // Fast compression: the live page asks a few times a second.
  encode_png(width, height, 8, std::vector<std::uint16_t>(rgb.begin(), rgb.end()), 3, nullptr, &out,
             "a PNG for the page");
  return out;
}

void write_image(const fs::path& path, int width, int height, int channels,
                 const std::vector<float>& pixels, int bit_depth, Encoding encoding,
                 const DisplayTransform* display) {
  if (!writes_without_oiio(path, channels, encoding, display)) {
    using Writer = void (*)(const fs::path&, int, int, int, const std::vector<float>&, int,
                            Encoding, const DisplayTransform*);
    static const auto writer =
        reinterpret_cast<Writer>(oiio_module_entry("dispatcher_write_image_with_oiio"));
    writer(path, width, height, channels, pixels, bit_depth, encoding, display);
    return;
  }
  write_png(path, width, height, pixels, bit_depth, encoding);
}

bool writes_without_oiio(const fs::path& path, int channels, Encoding encoding,
                         const DisplayTransform* display) {
  return lower_extension(path) == ".png" && channels == 3 &&
         !(encoding == Encoding::Linear && display);
}

}  // namespace dispatcher
