// Image error, prefix films and the trade summary of `dispatcher compare`.
#include "dispatcher/compare/compare_report.h"
#include "dispatcher/compare/metrics.h"
#include "dispatcher/run/film.h"
#include "dispatcher/run/partition.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace dispatcher;

namespace {

DisplayImage grey(int w, int h, float v) {
  DisplayImage img;
  img.width = w, img.height = h;
  img.rgb.assign(size_t(w) * h * 3, v);
  return img;
}

// Pixel value of sample i: different per sample, so prefixes differ from the whole.
float sample_value(int x, int y, int i, int c) {
  return float((x * 7 + y * 3 + i * 5 + c) % 13) / 12.f;
}

Tile tile_for(const Bucket& b) {
  Tile t;
  t.bucket = b;
  for (int y = b.rect.y0; y < b.rect.y1; ++y)
    for (int x = b.rect.x0; x < b.rect.x1; ++x)
      for (int c = 0; c < 3; ++c) {
        double sum = 0;
        for (int i = b.sample_begin; i < b.sample_end; ++i) sum += sample_value(x, y, i, c);
        t.pixels.push_back(float(sum / b.samples()));
      }
  return t;
}

CompareRow row(const std::string& engine, double seconds, double rmse, bool reference = false) {
  CompareRow r;
  r.engine = engine;
  r.id = engine + std::to_string(seconds);
  r.settings = "s=" + std::to_string(seconds);
  r.ok = true;
  r.wall_seconds = seconds;
  r.own = ImageMetrics{};
  r.own->rmse = rmse;
  r.own_reference = reference;
  return r;
}

}  // namespace

TEST(CompareMetrics, IdenticalImagesHaveNoError) {
  auto m = compare_images(grey(8, 4, 0.5f), grey(8, 4, 0.5f));
  EXPECT_EQ(m.rmse, 0);
  EXPECT_TRUE(std::isinf(m.psnr));
  EXPECT_EQ(m.rel_mse, 0);
  EXPECT_EQ(m.over_1, 0);
  EXPECT_EQ(m.over_4, 0);
}

TEST(CompareMetrics, OnePixelTwoStepsOff) {
  DisplayImage a = grey(8, 4, 0.5f), ref = grey(8, 4, 0.5f);
  a.rgb[(2 * 8 + 5) * 3 + 1] = 0.5f + 2.f / 255;  // pixel (5, 2), green
  auto m = compare_images(a, ref);
  const double d = 2.0 / 255, n = 8 * 4 * 3;
  EXPECT_NEAR(m.rmse, std::sqrt(d * d / n), 1e-6);
  EXPECT_NEAR(m.psnr, 20 * std::log10(1 / m.rmse), 1e-3);
  EXPECT_NEAR(m.rel_mse, d * d / (0.25 + 0.01) / n, 1e-8);
  EXPECT_NEAR(m.worst, d, 1e-6);
  EXPECT_EQ(m.worst_x, 5);
  EXPECT_EQ(m.worst_y, 2);
  EXPECT_DOUBLE_EQ(m.over_1, 1.0 / 32);
  EXPECT_EQ(m.over_4, 0);
}

TEST(CompareMetrics, OneStepIsNotBeyondOneStep) {
  DisplayImage a = grey(4, 4, 100.f / 255), ref = grey(4, 4, 101.f / 255);
  auto m = compare_images(a, ref);
  EXPECT_EQ(m.over_1, 0);
  a.rgb[0] = 96.f / 255;  // five steps
  m = compare_images(a, ref);
  EXPECT_DOUBLE_EQ(m.over_4, 1.0 / 16);
  EXPECT_DOUBLE_EQ(m.over_1, 1.0 / 16);
}

TEST(CompareMetrics, SizesMustMatch) {
  EXPECT_THROW(compare_images(grey(4, 4, 0), grey(4, 5, 0)), Error);
}

TEST(CompareMetrics, HeatMapSaturatesAtFullScale) {
  DisplayImage a = grey(2, 1, 0.f), ref = grey(2, 1, 0.f);
  a.rgb[0] = 1.f;  // pixel 0 far off, pixel 1 exact
  auto heat = heat_map(a, ref, 16.f / 255);
  EXPECT_EQ(heat[0], 1.f);
  EXPECT_EQ(heat[2], 1.f);  // white
  EXPECT_EQ(heat[3] + heat[4] + heat[5], 0.f);
}

TEST(ComparePrefix, PartitionEndsRangesAtEveryCount) {
  Job job;
  job.width = 40, job.height = 20, job.spp = 8, job.engine = "builtin";
  Capabilities caps;
  caps.sample_ranges = true;
  Partition p = prefix_partition(job, caps, {1, 2, 8});
  ASSERT_EQ(p.buckets.size(), 2u * 3u);  // two 32-px tiles, three ranges
  EXPECT_EQ(p.buckets[0].sample_begin, 0);
  EXPECT_EQ(p.buckets[0].sample_end, 1);
  EXPECT_EQ(p.buckets[2].sample_begin, 1);
  EXPECT_EQ(p.buckets[4].sample_begin, 2);
  EXPECT_EQ(p.buckets[5].sample_end, 8);
  caps.sample_ranges = false;
  EXPECT_THROW(prefix_partition(job, caps, {1, 8}), Error);
}

TEST(ComparePrefix, FilmKeepsTheImageOfEveryPrefix) {
  Job job;
  job.width = 40, job.height = 20, job.spp = 8, job.engine = "builtin";
  Capabilities caps;
  caps.sample_ranges = true;
  const std::vector<int> counts{1, 2, 4, 8};
  Partition p = prefix_partition(job, caps, counts);
  Film film(job.width, job.height, 3, p.buckets, counts);
  for (auto it = p.buckets.rbegin(); it != p.buckets.rend(); ++it) film.add(tile_for(*it));
  ASSERT_TRUE(film.complete());
  for (int k : counts) {
    const auto& img = film.prefix_pixels(k);
    // The same as the mean of samples [0, k) computed directly.
    Bucket whole;
    whole.rect = {0, 0, job.width, job.height};
    whole.sample_begin = 0, whole.sample_end = k;
    Tile direct = tile_for(whole);
    ASSERT_EQ(img.size(), direct.pixels.size());
    for (size_t i = 0; i < img.size(); ++i) ASSERT_NEAR(img[i], direct.pixels[i], 1e-6) << k;
  }
  EXPECT_THROW(film.prefix_pixels(3), Error);
}

TEST(CompareTrade, ParetoAndCheapestWithinTarget) {
  CompareResult r;
  r.engines = {"a", "b"};
  r.target_rmse = 0.01;
  r.rows = {row("a", 1, 0.05),    row("a", 2, 0.008), row("a", 3, 0.009),
            row("a", 8, 0, true), row("b", 4, 0.004), row("b", 9, 0, true)};
  mark_pareto(r);
  EXPECT_TRUE(r.rows[0].pareto);
  EXPECT_TRUE(r.rows[1].pareto);
  EXPECT_FALSE(r.rows[2].pareto);  // slower and worse than the 2 s run
  auto cheapest = cheapest_within_target(r);
  ASSERT_EQ(cheapest.size(), 2u);
  EXPECT_EQ(cheapest[0].second, &r.rows[1]);
  EXPECT_EQ(cheapest[1].second, &r.rows[4]);
  auto lines = summary_lines(r);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_NE(lines[2].find("at RMSE 2.55/255: a (s=2.000000) takes 0.50x the time of b"),
            std::string::npos)
      << lines[2];
  // Below the target of neither: the ratio at the lowest error both reach.
  r.target_rmse = 0.001;
  lines = summary_lines(r);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_NE(lines[0].find("no setting below its reference reaches"), std::string::npos);
  EXPECT_NE(lines[2].find("at RMSE 2.04/255 (the lowest error both reach): a (s=2.000000) takes "
                          "0.50x the time of b"),
            std::string::npos)
      << lines[2];
}

TEST(CompareTrade, EfficiencyIsOneOverMseTimesTime) {
  const CompareRow fast = row("a", 2, 0.01), slow = row("a", 4, 0.01), better = row("a", 2, 0.005);
  EXPECT_DOUBLE_EQ(render_efficiency(fast), 1 / (0.01 * 0.01 * 2));
  EXPECT_DOUBLE_EQ(render_efficiency(fast) / render_efficiency(slow), 2);    // half the time
  EXPECT_DOUBLE_EQ(render_efficiency(better) / render_efficiency(fast), 4);  // a quarter the MSE
  EXPECT_EQ(render_efficiency(row("a", 8, 0, true)), 0) << "the reference has no error to count";
  CompareRow failed = fast;
  failed.ok = false;
  EXPECT_EQ(render_efficiency(failed), 0);
  EXPECT_EQ(render_efficiency(fast, /*common=*/true), 0) << "no common metrics";
}
