#include "dispatcher/core/labels.h"

#include "adapters/engine.h"
#include "dispatcher/core/html.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <vector>

using namespace dispatcher;

namespace {

// The bounding box [x0, x1) x [y0, y1) of the pixels that are no longer black.
struct Ink {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
  bool any() const { return x1 >= 0; }
};
Ink inked(const std::vector<float>& rgb, int width) {
  Ink box;
  const int height = int(rgb.size() / (3 * size_t(width)));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const float* p = &rgb[(size_t(y) * width + x) * 3];
      if (p[0] + p[1] + p[2] > 0) {
        box.x0 = std::min(box.x0, x), box.y0 = std::min(box.y0, y);
        box.x1 = std::max(box.x1, x + 1), box.y1 = std::max(box.y1, y + 1);
      }
    }
  return box;
}

}  // namespace

TEST(Labels, TextIsDrawnWhereAskedInTheFont) {
  std::vector<float> pixels(200 * 40 * 3, 0.f);
  const float white[3] = {1, 1, 1};
  draw_label(pixels, 200, 10, 5, "rank 12", 12, white, kLabelFont);
  const Ink box = inked(pixels, 200);
  ASSERT_TRUE(box.any());
  // The top-left corner of the ink where asked, its width what label_width says (to a pixel:
  // a glyph's outermost column may have no coverage).
  EXPECT_NEAR(box.x0, 10, 1);
  EXPECT_NEAR(box.y0, 5, 1);
  EXPECT_LE(box.y1, 5 + 16);
  EXPECT_NEAR(box.x1 - box.x0, label_width("rank 12", 12, kLabelFont), 2);
  EXPECT_GT(box.x1 - box.x0, 20);
  EXPECT_GT(box.y1 - box.y0, 6);
  // Coverage blends the colour over what is there: the glyphs' edges are grey.
  int grey = 0;
  for (float v : pixels) grey += v > 0 && v < 1;
  EXPECT_GT(grey, 10);
}

// Right and centre alignment move the same ink; what falls outside is cut off, not wrapped.
TEST(Labels, AlignedTextAndTheImageEdge) {
  const float white[3] = {1, 1, 1};
  std::vector<float> right(200 * 40 * 3, 0.f), centre(200 * 40 * 3, 0.f);
  draw_label(right, 200, 150, 20, "spp=4", 12, white, kLabelFont, TextAlignX::Right,
             TextAlignY::Bottom);
  draw_label(centre, 200, 100, 20, "spp=4", 12, white, kLabelFont, TextAlignX::Center,
             TextAlignY::Center);
  const Ink r = inked(right, 200), c = inked(centre, 200);
  const int w = label_width("spp=4", 12, kLabelFont);
  EXPECT_NEAR(r.x1, 150, 1);
  EXPECT_NEAR(r.y1, 20, 1);
  EXPECT_LE(std::abs(c.x0 + c.x1 - 200), 2);
  EXPECT_LE(std::abs(c.y0 + c.y1 - 40), 2);
  EXPECT_NEAR(r.x1 - r.x0, w, 2);
  std::vector<float> edge(20 * 10 * 3, 0.f);
  draw_label(edge, 20, 15, 5, "a long label", 12, white, kLabelFont);
  EXPECT_NEAR(inked(edge, 20).x0, 15, 1);
  for (int y = 0; y < 10; ++y) EXPECT_EQ(edge[size_t(y) * 20 * 3], 0.f) << "wrapped round";
  std::vector<float> box(10 * 10 * 3, 0.f);
  fill_box(box, 10, -5, 8, 3, 20, white);  // clipped to x 0..3, y 8..9
  const Ink b = inked(box, 10);
  EXPECT_EQ(b.x0, 0);
  EXPECT_EQ(b.x1, 4);
  EXPECT_EQ(b.y0, 8);
  EXPECT_EQ(b.y1, 10);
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
  const float white[3] = {1, 1, 1};
  const std::filesystem::path missing = "/nonexistent/NoSuchFont.ttf";
  try {
    draw_label(pixels, 20, 0, 0, "x", 12, white, missing);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/NoSuchFont.ttf"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("fonts-dejavu-core"), std::string::npos);
  }
  EXPECT_THROW(label_width("x", 12, missing), Error);
}

// The pages' embedded images: base64 as RFC 4648 gives it (its test vectors), any byte.
TEST(Html, Base64IsRfc4648) {
  EXPECT_EQ(base64(""), "");
  EXPECT_EQ(base64("f"), "Zg==");
  EXPECT_EQ(base64("fo"), "Zm8=");
  EXPECT_EQ(base64("foo"), "Zm9v");
  EXPECT_EQ(base64("foob"), "Zm9vYg==");
  EXPECT_EQ(base64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64(std::string("\xff\x00\xfe", 3)), "/wD+");
  EXPECT_EQ(data_uri("foo"), "data:image/png;base64,Zm9v");
}
