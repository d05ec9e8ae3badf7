#include "dispatcher/core/labels.h"

#include "adapters/engine.h"

#include <gtest/gtest.h>

#include <vector>

using namespace dispatcher;

namespace {

// The bounding box of the pixels that are no longer black.
OIIO::ROI inked(const OIIO::ImageBuf& img) {
  OIIO::ROI box;
  for (int y = 0; y < img.spec().height; ++y)
    for (int x = 0; x < img.spec().width; ++x) {
      float p[3];
      img.getpixel(x, y, p, 3);
      if (p[0] + p[1] + p[2] > 0) box = OIIO::roi_union(box, OIIO::ROI(x, x + 1, y, y + 1));
    }
  return box;
}

}  // namespace

TEST(Labels, TextIsDrawnWhereAskedInTheFont) {
  std::vector<float> pixels(200 * 40 * 3, 0.f);
  OIIO::ImageBuf img(OIIO::ImageSpec(200, 40, 3, OIIO::TypeDesc::FLOAT), pixels.data());
  const float white[3] = {1, 1, 1};
  draw_label(img, 10, 5, "rank 12", 12, white, kLabelFont);
  const OIIO::ROI box = inked(img);
  ASSERT_TRUE(box.defined());
  EXPECT_GE(box.xbegin, 10);
  EXPECT_GE(box.ybegin, 5);
  EXPECT_LE(box.yend, 5 + 16);
  EXPECT_LE(box.width(), label_width("rank 12", 12, kLabelFont) + 2);
  EXPECT_GT(box.width(), 20);
  float p[3];  // drawn into the caller's pixels
  img.getpixel(box.xbegin, box.ybegin, p, 3);
  EXPECT_EQ(pixels[(size_t(box.ybegin) * 200 + box.xbegin) * 3], p[0]);
}

TEST(Labels, WidthGrowsWithTheTextAndFitCutsIt) {
  const int one = label_width("spp=4", 12, kLabelFont);
  EXPECT_GT(one, 0);
  EXPECT_GT(label_width("spp=4 max_depth=8", 12, kLabelFont), one);
  EXPECT_EQ(label_width("", 12, kLabelFont), 0);
  EXPECT_EQ(fit_label("spp=4", 1000, 12, kLabelFont), "spp=4");
  const std::string cut = fit_label("antialias=0.3 jitter=off quality=9", 60, 12, kLabelFont);
  EXPECT_LE(label_width(cut, 12, kLabelFont), 60);
  EXPECT_FALSE(cut.empty());
  EXPECT_EQ(std::string("antialias=0.3 jitter=off quality=9").rfind(cut, 0), 0u);
  EXPECT_EQ(fit_label("wide", 0, 12, kLabelFont), "");
}

TEST(Labels, AMissingFontIsAnErrorThatNamesIt) {
  std::vector<float> pixels(20 * 20 * 3, 0.f);
  OIIO::ImageBuf img(OIIO::ImageSpec(20, 20, 3, OIIO::TypeDesc::FLOAT), pixels.data());
  const float white[3] = {1, 1, 1};
  const std::filesystem::path missing = "/nonexistent/NoSuchFont.ttf";
  try {
    draw_label(img, 0, 0, "x", 12, white, missing);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/NoSuchFont.ttf"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("fonts-dejavu-core"), std::string::npos);
  }
  EXPECT_THROW(label_width("x", 12, missing), Error);
}
