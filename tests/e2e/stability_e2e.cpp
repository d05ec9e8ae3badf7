// End-to-end: samples that overflow to infinity never reach the image; the dispatcher's
// report counts them for each bucket that dropped them.
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

using namespace e2e;
using nlohmann::json;

namespace {

// Four lights of rgb 1e308 straight above a white floor: each is finite, their sum is not.
// The camera looks down; the floor (a box top) covers the left half of the view, the sky
// (0.25) is seen in the right half.
const char* kOverflowScene = R"(#version 3.7;
global_settings { assumed_gamma 1 }
camera { location <0, 5, -1> look_at <0, 0, 0> right x up y }
light_source { <-2, 10, 0>, rgb 1e308 }
light_source { <-3, 10, 0>, rgb 1e308 }
light_source { <-2, 10, 1>, rgb 1e308 }
light_source { <-1, 10, 0>, rgb 1e308 }
background { rgb 0.25 }
box { <-20, -1, -20>, <0, 0, 20> pigment { rgb 1 } finish { ambient 0 diffuse 1 } }
)";

struct Stability : DispatcherTest {};

}  // namespace

TEST_F(Stability, InfiniteSamplesAreCountedPerBucketAndTheImageStaysFinite) {
  write("overflow.pov", kOverflowScene);
  const int w = 32, h = 32, spp = 4;
  auto r =
      render(3, {"overflow.pov", "-o", "overflow.exr", "--width", std::to_string(w), "--height",
                 std::to_string(h), "--spp", std::to_string(spp), "--bucket-size", "16"});
  ASSERT_EQ(r.code, 0) << r.err;

  const Image img = read_image(dir / "overflow.exr");
  ASSERT_TRUE(img.ok());
  ASSERT_EQ(img.width, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        const float v = img.pixels[(std::size_t(y) * w + x) * img.channels + c];
        ASSERT_TRUE(std::isfinite(v)) << x << "," << y;
        // Left: every sample dropped, so black; right: the sky.
        EXPECT_NEAR(v, x < w / 2 ? 0.0f : 0.25f, 1e-6) << x << "," << y;
      }
    }
  }

  const json rep = json::parse(slurp(dir / "overflow.exr.report.json"));
  ASSERT_EQ(rep["buckets"].size(), 4u);
  long long total = 0;
  for (const auto& b : rep["buckets"]) {
    const long long bad = b["bad_samples"].get<long long>();
    const bool floor = b["rect"][0].get<int>() < w / 2;
    EXPECT_EQ(bad, floor ? 16LL * 16 * spp : 0) << "bucket " << b["id"];
    total += bad;
  }
  EXPECT_EQ(rep["bad_samples"].get<long long>(), total);
  EXPECT_EQ(total, 2LL * 16 * 16 * spp);
}
