// The border fractions must make Blender render exactly the bucket's pixels.
#include "adapters/blender/blender_border.h"

#include <gtest/gtest.h>

using namespace dispatcher;
using namespace dispatcher::blender;

TEST(BlenderBorder, EveryPixelEdgeOfEverySizeUpTo4096LandsExactly) {
  for (int size = 1; size <= 4096; ++size)
    for (int p = 0; p <= size; ++p) {
      Border b = border_for({p, 0, size, 1}, size, 1);
      ASSERT_EQ(blender_pixel(b.min_x, size), p) << "edge " << p << " of " << size;
    }
}

TEST(BlenderBorder, PlainFractionsWouldMissSomePixels) {
  // Why the half-pixel: p / size in float32 truncates to p - 1 for some p.
  int misses = 0;
  for (int size = 1; size <= 1024; ++size)
    for (int p = 0; p <= size; ++p)
      misses += blender_pixel(static_cast<float>(double(p) / size), size) != p;
  EXPECT_GT(misses, 0);
}

TEST(BlenderBorder, FarEdgesAreExactlyOneAndRowsCountFromTheBottom) {
  Border b = border_for({16, 0, 64, 16}, 64, 48);  // the top-right strip
  EXPECT_EQ(b.max_x, 1.f);
  EXPECT_EQ(b.max_y, 1.f);
  EXPECT_EQ(blender_pixel(b.min_x, 64), 16);
  EXPECT_EQ(blender_pixel(b.min_y, 48), 32);       // rows 32..47 from the bottom
  Border c = border_for({0, 32, 37, 48}, 64, 48);  // the bottom-left corner
  EXPECT_EQ(c.min_x, 0.f);
  EXPECT_EQ(c.min_y, 0.f);
  EXPECT_EQ(blender_pixel(c.max_x, 64), 37);
  EXPECT_EQ(blender_pixel(c.max_y, 48), 16);
}
