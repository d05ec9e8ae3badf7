// The native readers (libpng, OpenEXR) give what OpenImageIO gives for the same file; what they
// leave to OpenImageIO goes to it; every failure names the file.
#include "dispatcher/core/image_read.h"

#include "dispatcher/core/errors.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <png.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

using namespace dispatcher;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
  auto d = fs::temp_directory_path() / ("image_read_test_" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}

// A test pattern of every value an 8- or 16-bit channel can take somewhere.
std::vector<float> pattern(int w, int h, int n) {
  std::vector<float> px(size_t(w) * h * n);
  for (size_t i = 0; i < px.size(); ++i) px[i] = float((i * 2654435761u) % 65536) / 65535.f;
  return px;
}

void write_with_oiio(const fs::path& path, int w, int h, int n, OIIO::TypeDesc type,
                     const std::vector<std::string>& names = {}) {
  OIIO::ImageSpec spec(w, h, n, type);
  if (!names.empty()) spec.channelnames = names;
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out && out->open(path.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pattern(w, h, n).data()));
  ASSERT_TRUE(out->close());
}

// A 4-bit palette image, interlaced: the cases libpng must expand.
void write_palette_png(const fs::path& path, int w, int h) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_TRUE(f);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_init_io(png, f);
  png_set_IHDR(png, info, w, h, 4, PNG_COLOR_TYPE_PALETTE, PNG_INTERLACE_ADAM7,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_color palette[16];
  for (int i = 0; i < 16; ++i)
    palette[i] = {png_byte(i * 16), png_byte(255 - i * 13), png_byte((i * 71) % 256)};
  png_set_PLTE(png, info, palette, 16);
  png_write_info(png, info);
  std::vector<png_byte> row(size_t(w + 1) / 2);
  const int passes = png_set_interlace_handling(png);
  for (int pass = 0; pass < passes; ++pass)
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; x += 2)
        row[size_t(x / 2)] = png_byte(((x + y) % 16) << 4 | ((x * y) % 16));
      png_write_row(png, row.data());
    }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
}

extern "C" DecodedImage dispatcher_read_image_with_oiio(const fs::path& path);

void expect_same(const fs::path& path) {
  const DecodedImage native = read_image(path), oiio = dispatcher_read_image_with_oiio(path);
  EXPECT_EQ(native.width, oiio.width) << path;
  EXPECT_EQ(native.height, oiio.height) << path;
  ASSERT_EQ(native.channels, oiio.channels) << path;
  EXPECT_EQ(native.float_file, oiio.float_file) << path;
  if (native.channels >= 3) {
    EXPECT_EQ(native.channel_names, oiio.channel_names) << path;
  }
  ASSERT_EQ(native.pixels.size(), oiio.pixels.size()) << path;
  size_t differ = 0;
  for (size_t i = 0; i < native.pixels.size(); ++i) differ += native.pixels[i] != oiio.pixels[i];
  EXPECT_EQ(differ, 0u) << path << ": values differ from OpenImageIO's";
}

}  // namespace

TEST(ImageRead, PngAndExrGiveOpenImageIOsValues) {
  const fs::path dir = temp_dir();
  write_with_oiio(dir / "rgb8.png", 37, 23, 3, OIIO::TypeDesc::UINT8);
  write_with_oiio(dir / "rgb16.png", 37, 23, 3, OIIO::TypeDesc::UINT16);
  write_with_oiio(dir / "grey.png", 37, 23, 1, OIIO::TypeDesc::UINT8);
  write_palette_png(dir / "palette.png", 37, 23);
  write_with_oiio(dir / "float.exr", 37, 23, 4, OIIO::TypeDesc::FLOAT);
  write_with_oiio(dir / "half.exr", 37, 23, 5, OIIO::TypeDesc::HALF, {"R", "G", "B", "A", "Z"});
  for (const char* name :
       {"rgb8.png", "rgb16.png", "grey.png", "palette.png", "float.exr", "half.exr"})
    expect_same(dir / name);
  const DecodedImage exr = read_image(dir / "half.exr");
  EXPECT_EQ(exr.channel_names, (std::vector<std::string>{"R", "G", "B", "A", "Z"}));
  EXPECT_TRUE(exr.float_file);
  EXPECT_EQ(read_image(dir / "palette.png").channels, 3);
  fs::remove_all(dir);
}

TEST(ImageRead, WhatItLeavesToOpenImageIOComesFromIt) {
  const fs::path dir = temp_dir();
  write_with_oiio(dir / "rgba.png", 9, 7, 4, OIIO::TypeDesc::UINT8);  // premultiplied on read
  write_with_oiio(dir / "rgb.tif", 9, 7, 3, OIIO::TypeDesc::UINT16);
  for (const char* name : {"rgba.png", "rgb.tif"}) {
    const DecodedImage got = read_image(dir / name);
    EXPECT_EQ(got.pixels, dispatcher_read_image_with_oiio(dir / name).pixels) << name;
    EXPECT_EQ(got.width, 9) << name;
  }
  fs::remove_all(dir);
}

TEST(ImageRead, AFailureNamesTheFile) {
  const fs::path dir = temp_dir();
  write_with_oiio(dir / "whole.png", 40, 30, 3, OIIO::TypeDesc::UINT8);
  write_with_oiio(dir / "whole.exr", 40, 30, 3, OIIO::TypeDesc::FLOAT);
  for (const char* name : {"whole.png", "whole.exr"}) {
    const std::string whole = (dir / name).string();
    std::ifstream in(whole, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    const fs::path cut = dir / (std::string("cut_") + name);
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    try {
      read_image(cut);
      ADD_FAILURE() << "a truncated file was read: " << cut;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(cut.string()), std::string::npos) << e.what();
    }
  }
  std::ofstream(dir / "notes.png") << "not an image at all";
  for (const fs::path& bad : {dir / "missing.png", dir / "notes.png"}) {
    try {
      read_image(bad);
      ADD_FAILURE() << "read " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
    }
  }
  fs::remove_all(dir);
}
