#include "dispatcher/core/image_read.h"

#include "dispatcher/core/errors.h"
#include "dispatcher/core/oiio_module.h"

#include <fmt/format.h>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfVersion.h>
#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

struct PngReader {
  png_structp png = nullptr;
  png_infop info = nullptr;
  std::string message;
  ~PngReader() { png_destroy_read_struct(&png, info ? &info : nullptr, nullptr); }
};

void png_failed(png_structp png, png_const_charp message) {
  static_cast<PngReader*>(png_get_error_ptr(png))->message = message;
  png_longjmp(png, 1);
}
void png_warned(png_structp, png_const_charp) {}

bool has_alpha(png_structp png, png_infop info) {
  return (png_get_color_type(png, info) & PNG_COLOR_MASK_ALPHA) ||
         png_get_valid(png, info, PNG_INFO_tRNS);
}

// Nothing when the file has alpha (left to OpenImageIO, see the header).
std::optional<DecodedImage> read_png(const fs::path& path, std::FILE* file) {
  PngReader r;
  r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &r, png_failed, png_warned);
  if (!r.png) throw Error(path.string() + ": cannot read the PNG: out of memory");
  r.info = png_create_info_struct(r.png);
  if (!r.info) throw Error(path.string() + ": cannot read the PNG: out of memory");
  DecodedImage img;
  std::vector<png_byte> bytes;
  std::vector<png_bytep> rows;
  if (setjmp(png_jmpbuf(r.png))) throw Error(path.string() + ": cannot read the PNG: " + r.message);
  png_init_io(r.png, file);
  png_set_user_limits(r.png, 1 << 16, 1 << 16);
  png_read_info(r.png, r.info);
  if (has_alpha(r.png, r.info)) return std::nullopt;
  png_set_expand(r.png);  // palette to RGB, grey below 8 bits to 8
  png_set_interlace_handling(r.png);
  png_read_update_info(r.png, r.info);
  const int w = int(png_get_image_width(r.png, r.info));
  const int h = int(png_get_image_height(r.png, r.info));
  const int n = png_get_channels(r.png, r.info), bits = png_get_bit_depth(r.png, r.info);
  if (static_cast<long long>(w) * h > kMaxImagePixels)
    throw Error(fmt::format("{}: a {}x{} PNG is too large", path.string(), w, h));
  const size_t stride = png_get_rowbytes(r.png, r.info);
  bytes.resize(stride * size_t(h));
  rows.resize(size_t(h));
  for (int y = 0; y < h; ++y) rows[size_t(y)] = bytes.data() + stride * size_t(y);
  png_read_image(r.png, rows.data());
  png_read_end(r.png, nullptr);
  img.width = w, img.height = h, img.channels = n;
  img.channel_names =
      n == 1 ? std::vector<std::string>{"Y"} : std::vector<std::string>{"R", "G", "B"};
  img.pixels.resize(size_t(w) * h * n);
  const size_t values = img.pixels.size();
  // Times the reciprocal, as OpenImageIO converts: the same floats to the last bit.
  for (size_t i = 0; i < values; ++i)
    img.pixels[i] = bits == 16 ? float((bytes[2 * i] << 8) | bytes[2 * i + 1]) * (1.f / 65535)
                               : float(bytes[i]) * (1.f / 255);
  return img;
}

// Every channel as float: R, G, B, A first, then the others in the file's (name) order.
DecodedImage read_exr(const fs::path& path) {
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i window = file.header().dataWindow();
    const int w = window.max.x - window.min.x + 1, h = window.max.y - window.min.y + 1;
    if (w <= 0 || h <= 0 || static_cast<long long>(w) * h > kMaxImagePixels)
      throw Error(fmt::format("{}: an EXR of {}x{} pixels cannot be read", path.string(), w, h));
    DecodedImage img;
    img.width = w, img.height = h, img.float_file = true;
    std::vector<std::string> names;
    for (auto c = file.header().channels().begin(); c != file.header().channels().end(); ++c)
      names.push_back(c.name());
    for (const char* first : {"A", "B", "G", "R"})
      if (auto it = std::find(names.begin(), names.end(), first); it != names.end())
        std::rotate(names.begin(), it, it + 1);
    img.channel_names = names;
    img.channels = int(names.size());
    img.pixels.resize(size_t(w) * h * names.size());
    const size_t xs = sizeof(float) * names.size(), ys = xs * size_t(w);
    char* origin =
        reinterpret_cast<char*>(img.pixels.data()) -
        (ptrdiff_t(window.min.x) * ptrdiff_t(xs) + ptrdiff_t(window.min.y) * ptrdiff_t(ys));
    Imf::FrameBuffer frame;
    for (size_t c = 0; c < names.size(); ++c)
      frame.insert(names[c], Imf::Slice(Imf::FLOAT, origin + c * sizeof(float), xs, ys));
    file.setFrameBuffer(frame);
    file.readPixels(window.min.y, window.max.y);
    return img;
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(path.string() + ": cannot read the EXR: " + e.what());
  }
}

}  // namespace

DecodedImage read_image(const fs::path& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!file) throw Error(path.string() + ": cannot open the image: " + std::strerror(errno));
  unsigned char magic[8] = {};
  const size_t got = std::fread(magic, 1, sizeof magic, file.get());
  if (got == 8 && png_sig_cmp(magic, 0, 8) == 0) {
    std::rewind(file.get());
    if (auto png = read_png(path, file.get())) return std::move(*png);
  } else if (got >= 4 && Imf::isImfMagic(reinterpret_cast<const char*>(magic))) {
    file.reset();
    return read_exr(path);
  }
  file.reset();
  return read_image_with_oiio(path);
}

DecodedImage read_image_with_oiio(const fs::path& path) {
  using Reader = DecodedImage (*)(const fs::path&);
  static const auto reader =
      reinterpret_cast<Reader>(oiio_module_entry("dispatcher_read_image_with_oiio"));
  return reader(path);
}

}  // namespace dispatcher
