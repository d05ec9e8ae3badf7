// The pixel sampler's low-discrepancy guarantees: stratified power-of-two prefixes in every
// dimension pair, decorrelated pairs, independent pixels, faster convergence than independent
// random numbers on smooth integrands.
#include "adapters/builtin/render/sampling.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <set>
#include <thread>
#include <vector>

namespace dispatcher::builtin {
namespace {

// Exactly one of the 2^m points in each dyadic box of area 2^-m, for every box shape.
void expect_net(const std::vector<std::pair<double, double>>& points, int m) {
  for (int m1 = 0; m1 <= m; ++m1) {
    const int nx = 1 << m1, ny = 1 << (m - m1);
    std::vector<int> count(static_cast<std::size_t>(nx) * ny, 0);
    for (auto [u, v] : points) ++count[static_cast<int>(u * nx) * ny + static_cast<int>(v * ny)];
    for (int c : count) ASSERT_EQ(c, 1) << "m " << m << ", box " << nx << " x " << ny;
  }
}

TEST(BuiltinSampling, EveryPowerOfTwoPrefixIsStratifiedInEveryPair) {
  for (std::uint32_t first : {0u, 4u, 10u, (1u << 20) + 2, (1u << 21) + 6}) {
    for (std::uint32_t pixel = 0; pixel < 6; ++pixel) {
      for (int m = 0; m <= 10; ++m) {
        std::vector<std::pair<double, double>> points;
        for (std::uint32_t s = 0; s < (1u << m); ++s) {
          const PixelSampler sampler(pixel * 7, pixel * 3 + 1, s, 42);
          points.emplace_back(sampler.get(first), sampler.get(first + 1));
        }
        expect_net(points, m);
      }
    }
  }
}

TEST(BuiltinSampling, ScramblingTheOrderKeepsAlignedBlocks) {
  for (std::uint64_t seed : {1ULL, 0x123456789abcdefULL, ~0ULL}) {
    for (int m = 0; m <= 12; ++m) {
      std::set<std::uint32_t> block;
      for (std::uint32_t i = 0; i < (1u << m); ++i) block.insert(owen_scramble(i, seed) >> m);
      EXPECT_EQ(block.size(), 1u) << "the first 2^" << m << " indices stay in one block";
      std::set<std::uint32_t> all;
      for (std::uint32_t i = 0; i < (1u << m); ++i) all.insert(owen_scramble(i, seed));
      EXPECT_EQ(all.size(), std::size_t{1} << m) << "a bijection";
    }
  }
  // The plain sequence: point 0 at the origin, then the halves, then the quarters.
  EXPECT_EQ(sobol_0(0), 0u);
  EXPECT_EQ(sobol_1(0), 0u);
  EXPECT_EQ(sobol_0(1), 1u << 31);
  EXPECT_EQ(sobol_1(1), 1u << 31);
  EXPECT_EQ(sobol_0(2), 1u << 30);
  EXPECT_EQ(sobol_1(2), 3u << 30);
  // Dimension 0 is the radical inverse in base 2: the index's bits reversed, bit by bit.
  std::mt19937 rng(3);
  for (int i = 0; i < 100000; ++i) {
    const std::uint32_t v =
        i < 64 ? ~0u >> (i % 32) << (i / 32) : static_cast<std::uint32_t>(rng());
    std::uint32_t reversed = 0;
    for (int b = 0; b < 32; ++b) reversed |= ((v >> b) & 1u) << (31 - b);
    ASSERT_EQ(sobol_0(v), reversed) << v;
  }
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sa += a[i], sb += b[i], saa += a[i] * a[i], sbb += b[i] * b[i], sab += a[i] * b[i];
  }
  return (sab / n - sa / n * sb / n) /
         std::sqrt((saa / n - sa / n * sa / n) * (sbb / n - sb / n * sb / n));
}

TEST(BuiltinSampling, PairsAndPixelsAreDecorrelated) {
  // Within a pixel: dimension 0 against dimensions of other pairs, over 64 samples. Sharing
  // one sample order would tie them through their top bits; an own order per pair leaves the
  // |r| of independent draws, about 1/8.
  for (std::uint32_t other : {2u, 3u, 5u, 1u << 20}) {
    double mean_abs = 0;
    const int pixels = 200;
    for (int p = 0; p < pixels; ++p) {
      std::vector<double> a, b;
      for (std::uint32_t s = 0; s < 64; ++s) {
        const PixelSampler sampler(p, 0, s, 5);
        a.push_back(sampler.get(0));
        b.push_back(sampler.get(other));
      }
      mean_abs += std::abs(correlation(a, b)) / pixels;
    }
    EXPECT_LT(mean_abs, 0.2) << "dimension " << other;
  }
  // Across pixels: the same sample of neighbouring pixels.
  std::vector<double> a, b;
  for (std::uint32_t x = 0; x < 2000; ++x) {
    a.push_back(sample_uniform(x, 9, 3, 0, 5));
    b.push_back(sample_uniform(x + 1, 9, 3, 0, 5));
  }
  EXPECT_LT(std::abs(correlation(a, b)), 0.1);
}

TEST(BuiltinSampling, ADrawIsTheSameWhateverWasDrawnBefore) {
  // Each thread keeps the seeds of the pixel it last drew for (sampling.cpp): a draw must not
  // depend on what that thread drew before it. The reference draws each value right after a
  // draw for another pixel; the others draw pixel by pixel, as tiles do, in a shuffled order,
  // and on another thread, over pairs the cache keeps and pairs beyond it.
  struct Draw {
    std::uint32_t x, y, sample, dimension;
    std::uint64_t seed;
  };
  std::vector<Draw> draws;
  for (std::uint32_t y = 0; y < 3; ++y)
    for (std::uint32_t x = 0; x < 4; ++x)
      for (std::uint32_t s = 0; s < 6; ++s)
        for (std::uint32_t d : {0u, 1u, 2u, 5u, 9u, 30u, 62u, 63u, 64u, 65u, 90u, 1u << 20})
          draws.push_back({x, y, s, d, y == 2 ? 7u : 3u});
  std::vector<double> reference;
  for (const Draw& d : draws) {
    (void)sample_uniform(d.x + 1000, d.y, 0, 0, d.seed);  // another pixel's seeds in between
    reference.push_back(sample_uniform(d.x, d.y, d.sample, d.dimension, d.seed));
  }
  auto draw_all = [&](const std::vector<std::size_t>& order) {
    std::vector<double> got(draws.size());
    for (const std::size_t i : order) {
      const Draw& d = draws[i];
      got[i] = PixelSampler(d.x, d.y, d.sample, d.seed).get(d.dimension);
    }
    return got;
  };
  std::vector<std::size_t> order(draws.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  EXPECT_EQ(draw_all(order), reference) << "pixel by pixel";
  std::mt19937 rng(11);
  std::shuffle(order.begin(), order.end(), rng);
  EXPECT_EQ(draw_all(order), reference) << "shuffled";
  std::vector<double> other;
  std::thread([&] { other = draw_all(order); }).join();
  EXPECT_EQ(other, reference) << "on another thread";
}

TEST(BuiltinSampling, SmoothIntegrandsConvergeFasterThanIndependentSamples) {
  // The integral of cos(u) * exp(v) over the unit square, over 400 pixels at 256 samples:
  // the RMS error against the exact value, and what independent samples give.
  const double exact = std::sin(1.0) * (std::exp(1.0) - 1);
  const int n = 256, pixels = 400;
  double se_sobol = 0, se_white = 0;
  for (int p = 0; p < pixels; ++p) {
    double sum_sobol = 0, sum_white = 0;
    for (int s = 0; s < n; ++s) {
      const PixelSampler sampler(p, 1, s, 3);
      sum_sobol += std::cos(sampler.get(6)) * std::exp(sampler.get(7));
      const WhiteNoise white(p, 1, s, 3);
      sum_white += std::cos(white.get(6)) * std::exp(white.get(7));
    }
    se_sobol += std::pow(sum_sobol / n - exact, 2) / pixels;
    se_white += std::pow(sum_white / n - exact, 2) / pixels;
  }
  std::printf("  RMS error at %d samples: scrambled Sobol' %.3g, independent %.3g\n", n,
              std::sqrt(se_sobol), std::sqrt(se_white));
  EXPECT_LT(std::sqrt(se_sobol), 0.1 * std::sqrt(se_white));
}

// The Blackman-Harris pixel filter: offsets within the window about the pixel's centre (twice
// the width either side), symmetric, with the window's spread (0.1385 of its span); width 0 is
// the box.
TEST(PixelFilter, OffsetsFollowTheWindow) {
  EXPECT_TRUE(PixelFilter().is_box());
  EXPECT_TRUE(PixelFilter(0).is_box());
  const PixelFilter f(1.5);
  ASSERT_FALSE(f.is_box());
  EXPECT_NEAR(f.offset(0), 0.5 - 1.5, 1e-9);
  EXPECT_NEAR(f.offset(0.5), 0.5, 1e-9);
  EXPECT_NEAR(f.offset(0.9999999), 0.5 + 1.5, 1e-4);  // steep: the window is nearly 0 there
  double sum = 0, sum2 = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const double u = (i + 0.5) / n;
    const double d = f.offset(u) - 0.5;
    EXPECT_NEAR(d, -(f.offset(1 - u) - 0.5), 1e-9);
    EXPECT_LE(std::abs(d), 1.5 + 1e-12);
    sum += d;
    sum2 += d * d;
  }
  EXPECT_NEAR(sum / n, 0, 1e-9);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.1385 * 3, 3e-3);
}

}  // namespace
}  // namespace dispatcher::builtin
