#include "adapters/builtin/render/height_image.h"

#include "dispatcher/core/image_read.h"

#include <fmt/format.h>

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>

namespace dispatcher::builtin {

namespace {

struct Reader {
  png_structp png = nullptr;
  png_infop info = nullptr;
  std::FILE* file = nullptr;
  std::string message;
  ~Reader() {
    png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    if (file) std::fclose(file);
  }
};

void failed(png_structp png, png_const_charp message) {
  static_cast<Reader*>(png_get_error_ptr(png))->message = message;
  png_longjmp(png, 1);
}
void warned(png_structp, png_const_charp) {}

// POV-Ray's conversions, in its arithmetic (float channel values, truncated to 16 bits).
double grey_height(unsigned v, unsigned max) {
  const float g = float(v) / float(max);
  return static_cast<unsigned short>(g * 65535.0f);
}
double colour8_height(unsigned r, unsigned g) {
  const float fr = float(r) / 255.0f, fg = float(g) / 255.0f;
  return static_cast<unsigned short>((fr * 256.0 + fg) * 255.0);
}
double colour16_height(unsigned r, unsigned g, unsigned b) {
  const float fr = float(r) / 65535.0f, fg = float(g) / 65535.0f, fb = float(b) / 65535.0f;
  return static_cast<unsigned short>((0.297 * fr + 0.589 * fg + 0.114 * fb) * 65535.0f);
}

}  // namespace

bool read_height_png(const std::filesystem::path& path, HeightImage& out, std::string& error) {
  Reader r;
  r.file = std::fopen(path.c_str(), "rb");
  if (!r.file) {
    error = fmt::format("cannot open \"{}\"", path.string());
    return false;
  }
  png_byte sig[8];
  if (std::fread(sig, 1, 8, r.file) != 8 || png_sig_cmp(sig, 0, 8) != 0) {
    error = fmt::format("\"{}\" is not a PNG file", path.string());
    return false;
  }
  r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &r, failed, warned);
  if (r.png) r.info = png_create_info_struct(r.png);
  if (!r.png || !r.info) {
    error = "out of memory reading \"" + path.string() + "\"";
    return false;
  }
  std::vector<png_byte> bytes;
  std::vector<png_bytep> rows;
  if (setjmp(png_jmpbuf(r.png))) {
    error = fmt::format("cannot read the PNG \"{}\": {}", path.string(), r.message);
    return false;
  }
  png_init_io(r.png, r.file);
  png_set_sig_bytes(r.png, 8);
  png_set_user_limits(r.png, 1 << 16, 1 << 16);
  png_read_info(r.png, r.info);
  const int type = png_get_color_type(r.png, r.info), bits = png_get_bit_depth(r.png, r.info);
  const bool palette = type == PNG_COLOR_TYPE_PALETTE;
  const bool colour = (type & PNG_COLOR_MASK_COLOR) && !palette;
  if (!palette && bits < 8) {
    error = fmt::format("a height_field from a grey PNG of {} bits per pixel (\"{}\")", bits,
                        path.string());
    return false;
  }
  if (palette) png_set_packing(r.png);  // one index per byte
  png_set_interlace_handling(r.png);
  png_read_update_info(r.png, r.info);
  const int w = int(png_get_image_width(r.png, r.info));
  const int h = int(png_get_image_height(r.png, r.info));
  if (static_cast<long long>(w) * h > kMaxImagePixels) {
    error = fmt::format("\"{}\": a {}x{} PNG is too large", path.string(), w, h);
    return false;
  }
  const int channels = png_get_channels(r.png, r.info);
  const std::size_t stride = png_get_rowbytes(r.png, r.info);
  bytes.resize(stride * std::size_t(h));
  rows.resize(std::size_t(h));
  for (int y = 0; y < h; ++y) rows[std::size_t(y)] = bytes.data() + stride * std::size_t(y);
  png_read_image(r.png, rows.data());
  png_read_end(r.png, nullptr);
  out.width = w;
  out.height = h;
  out.palette = palette;
  out.heights.resize(std::size_t(w) * std::size_t(h));
  const int bytes_per = bits == 16 ? 2 : 1;
  for (int y = 0; y < h; ++y) {
    const png_byte* row = rows[std::size_t(y)];
    for (int x = 0; x < w; ++x) {
      auto channel = [&](int c) -> unsigned {
        const png_byte* v = row + (std::size_t(x) * channels + c) * bytes_per;
        return bytes_per == 2 ? (unsigned(v[0]) << 8) | v[1] : v[0];
      };
      double value;
      if (palette) {
        value = channel(0) * 256.0;
      } else if (!colour) {
        value = grey_height(channel(0), bits == 16 ? 65535 : 255);
      } else if (bits == 16) {
        value = colour16_height(channel(0), channel(1), channel(2));
      } else {
        value = colour8_height(channel(0), channel(1));
      }
      out.heights[std::size_t(y) * w + x] = value;
    }
  }
  return true;
}

namespace {

// The palette indices of a GIF's first image (LZW-decoded); false with the reason in error.
bool decode_gif(const std::vector<unsigned char>& f, int& w, int& h,
                std::vector<unsigned char>& indices, std::string& error) {
  std::size_t at = 0;
  auto need = [&](std::size_t n) { return at + n <= f.size(); };
  if (!need(13) || f[0] != 'G' || f[1] != 'I' || f[2] != 'F') {
    error = "not a GIF file";
    return false;
  }
  const unsigned flags = f[10];
  at = 13;
  if (flags & 0x80) at += 3u * (1u << ((flags & 7) + 1));  // the global colour table
  for (;;) {
    if (!need(1)) break;
    const unsigned char block = f[at++];
    if (block == 0x21) {  // an extension: its label, then sub-blocks up to an empty one
      ++at;
      while (need(1) && f[at] != 0) at += 1 + f[at];
      ++at;
      continue;
    }
    if (block != 0x2C) break;
    if (!need(9)) break;
    w = f[at + 4] | (f[at + 5] << 8);
    h = f[at + 6] | (f[at + 7] << 8);
    const unsigned image_flags = f[at + 8];
    at += 9;
    if (image_flags & 0x40) {
      error = "an interlaced GIF (POV-Ray refuses them too)";
      return false;
    }
    if (image_flags & 0x80) at += 3u * (1u << ((image_flags & 7) + 1));
    if (!need(1) || w <= 0 || h <= 0 || static_cast<long long>(w) * h > kMaxImagePixels) break;
    const int min_size = f[at++];
    if (min_size < 1 || min_size > 11) break;
    std::vector<unsigned char> data;
    while (need(1) && f[at] != 0) {
      const std::size_t n = f[at];
      if (!need(1 + n)) break;
      data.insert(data.end(), f.begin() + static_cast<std::ptrdiff_t>(at + 1),
                  f.begin() + static_cast<std::ptrdiff_t>(at + 1 + n));
      at += 1 + n;
    }
    // LZW, codes packed from the least significant bit.
    const int clear = 1 << min_size, end = clear + 1;
    std::vector<int> prefix(4096, -1);
    std::vector<unsigned char> suffix(4096, 0), stack;
    for (int i = 0; i < clear; ++i)
      suffix[static_cast<std::size_t>(i)] = static_cast<unsigned char>(i);
    int size = min_size + 1, next = end + 1, old = -1;
    unsigned char first = 0;
    std::size_t bit = 0;
    const std::size_t total = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    indices.clear();
    indices.reserve(total);
    while (indices.size() < total && bit + static_cast<std::size_t>(size) <= data.size() * 8) {
      int code = 0;
      for (int b = 0; b < size; ++b, ++bit) code |= ((data[bit / 8] >> (bit % 8)) & 1) << b;
      if (code == clear) {
        size = min_size + 1;
        next = end + 1;
        old = -1;
        continue;
      }
      if (code == end) break;
      if (old < 0) {
        if (code >= clear) break;
        first = static_cast<unsigned char>(code);
        indices.push_back(first);
        old = code;
        continue;
      }
      const int in = code;
      stack.clear();
      if (code >= next) {  // the code being defined: the previous string and its first
        stack.push_back(first);
        code = old;
      }
      while (code >= clear) {
        stack.push_back(suffix[static_cast<std::size_t>(code)]);
        code = prefix[static_cast<std::size_t>(code)];
        if (code < 0) break;
      }
      if (code < 0) break;
      first = static_cast<unsigned char>(code);
      stack.push_back(first);
      for (auto it = stack.rbegin(); it != stack.rend() && indices.size() < total; ++it)
        indices.push_back(*it);
      if (next < 4096) {
        prefix[static_cast<std::size_t>(next)] = old;
        suffix[static_cast<std::size_t>(next)] = first;
        ++next;
        if (next == (1 << size) && size < 12) ++size;
      }
      old = in;
    }
    if (indices.size() < total) {
      error = "its image data ends early";
      return false;
    }
    return true;
  }
  error = "no image in it";
  return false;
}

}  // namespace

bool read_height_gif(const std::filesystem::path& path, bool pot, HeightImage& out,
                     std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = fmt::format("cannot open \"{}\"", path.string());
    return false;
  }
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                         std::istreambuf_iterator<char>());
  int w = 0, h = 0;
  std::vector<unsigned char> idx;
  if (!decode_gif(bytes, w, h, idx, error)) {
    error = fmt::format("cannot read the GIF \"{}\": {}", path.string(), error);
    return false;
  }
  if (pot && w % 2 != 0) {
    error = fmt::format("\"{}\" is not a POT file: its width {} is odd", path.string(), w);
    return false;
  }
  const int width = pot ? w / 2 : w;
  out.width = width;
  out.height = h;
  out.palette = !pot;
  out.heights.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
      const unsigned v = idx[row + static_cast<std::size_t>(x)];
      out.heights[static_cast<std::size_t>(y) * width + x] =
          pot ? grey_height(v << 8 | idx[row + static_cast<std::size_t>(x + width)], 65535)
              : v * 256.0;
    }
  }
  return true;
}

}  // namespace dispatcher::builtin
