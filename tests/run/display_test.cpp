// The scene's colour management on display-referred output, with Blender's own OCIO config
// (a failure where Blender is not installed). blender_corpus_e2e.cpp holds it to Blender's files.
#include "dispatcher/run/display.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

using namespace dispatcher;
namespace fs = std::filesystem;

namespace {

const std::string kConfig = "/usr/share/blender/datafiles/colormanagement/config.ocio";

DisplayTransform view(const std::string& v, const std::string& look = "", float exposure = 0,
                      float gamma = 1) {
  return DisplayTransform{kConfig, "sRGB", v, look, exposure, gamma, 0};
}

std::string error_of(const DisplayTransform& t) {
  try {
    check_display_transform(t);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

#define NEEDS_BLENDERS_CONFIG() \
  if (!fs::exists(kConfig))     \
  FAIL() << kConfig << " is not installed (scripts/setup installs blender)"

}  // namespace

TEST(Display, BlendersRounding) {
  EXPECT_EQ(quantise(0.f, 8), 0);
  EXPECT_EQ(quantise(-1.f, 8), 0);
  EXPECT_EQ(quantise(std::nanf(""), 16), 0);
  EXPECT_EQ(quantise(1.5f, 8), 255);
  EXPECT_EQ(quantise(0.5f / 255.f, 8), 1);  // half way rounds up
  EXPECT_EQ(quantise(0.49f / 255.f, 8), 0);
  EXPECT_EQ(quantise(1.f, 16), 65535);
  EXPECT_EQ(quantise(0.5f, 16), 32768);
}

TEST(Display, LooksAndTheirProcessSpace) {
  NEEDS_BLENDERS_CONFIG();
  EXPECT_EQ(look_process_space(kConfig, "Medium High Contrast"), "Filmic Log");
  EXPECT_EQ(look_process_space(kConfig, "Very Low Contrast"), "Filmic Log");
  EXPECT_EQ(look_process_space(kConfig, "No Such Look"), "");
}

TEST(Display, UnknownNamesSayWhatTheConfigHas) {
  NEEDS_BLENDERS_CONFIG();
  EXPECT_EQ(error_of(view("Filmic", "High Contrast", 1, 2)), "(no error)");
  EXPECT_NE(error_of(view("Filmik"))
                .find("view transform 'Filmik' is not a view of display "
                      "'sRGB'"),
            std::string::npos);
  EXPECT_NE(error_of(view("Filmik")).find("'Filmic'"), std::string::npos);
  EXPECT_NE(error_of(view("Filmic", "Loud")).find("look 'Loud' is not in"), std::string::npos);
  DisplayTransform t = view("Filmic");
  t.display = "Cinema";
  EXPECT_NE(error_of(t).find("display device 'Cinema'"), std::string::npos);
  t = view("Filmic");
  t.config = "/nonexistent/config.ocio";
  EXPECT_NE(error_of(t).find("'/nonexistent/config.ocio' does not exist"), std::string::npos);
  EXPECT_NE(error_of(view("Filmic", "", 0, 0)).find("gamma must be positive"), std::string::npos);
}

TEST(Display, StandardIsSrgbExposureScalesAndAlphaIsKept) {
  NEEDS_BLENDERS_CONFIG();
  // RGBA, premultiplied: opaque grey, a half-covered grey (the same colour), and empty.
  std::vector<float> px{0.2f, 0.2f, 0.2f, 1.f, 0.1f, 0.1f, 0.1f, 0.5f, 0.f, 0.f, 0.f, 0.f};
  auto shown = display_values(view("Standard"), 3, 1, 4, px);
  const float srgb = 1.055f * std::pow(0.2f, 1 / 2.4f) - 0.055f;
  EXPECT_NEAR(shown[0], srgb, 2e-3);  // Blender's sRGB is a 1D LUT
  EXPECT_FLOAT_EQ(shown[4], shown[0]) << "colour is un-premultiplied before the view";
  EXPECT_EQ(shown[7], 0.5f);
  EXPECT_EQ(shown[11], 0.f);
  auto brighter = display_values(view("Standard", "", 1), 3, 1, 4, px);
  std::vector<float> doubled{0.4f, 0.4f, 0.4f, 1.f};
  EXPECT_FLOAT_EQ(brighter[0], display_values(view("Standard"), 1, 1, 4, doubled)[0]);
  auto gamma = display_values(view("Standard", "", 0, 2), 3, 1, 4, px);
  EXPECT_NEAR(gamma[0], std::sqrt(shown[0]), 1e-6);
  auto filmic = display_values(view("Filmic"), 3, 1, 4, px);
  EXPECT_GT(std::abs(filmic[0] - shown[0]), 0.02) << "Filmic is not the sRGB curve";
}

TEST(Display, SixteenBitTiffIsPremultipliedTheRestStraight) {
  NEEDS_BLENDERS_CONFIG();
  std::vector<float> px{0.1f, 0.1f, 0.1f, 0.5f};
  auto shown = display_values(view("Filmic"), 1, 1, 4, px);
  auto png = encode_display(view("Filmic"), 1, 1, 4, px, 16, false);
  auto tif8 = encode_display(view("Filmic"), 1, 1, 4, px, 8, true);
  auto tif16 = encode_display(view("Filmic"), 1, 1, 4, px, 16, true);
  EXPECT_FALSE(png.associated_alpha);
  EXPECT_FALSE(tif8.associated_alpha);
  EXPECT_TRUE(tif16.associated_alpha);
  EXPECT_EQ(png.values[0], quantise(shown[0], 16));
  EXPECT_EQ(tif8.values[0], quantise(shown[0], 8));
  EXPECT_EQ(tif16.values[0], quantise(shown[0] * 0.5f, 16));
  EXPECT_EQ(tif16.values[3], 32768);
}
