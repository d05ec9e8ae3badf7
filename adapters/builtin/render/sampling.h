// Random numbers as pure functions: every value is a function of (pixel x, pixel y, sample
// index, dimension, seed) and nothing else -- not of the rank, thread, bucket or order of work.
// Any split of an image into tiles and sample ranges therefore reproduces the same pixels.
#pragma once

#include "adapters/builtin/geometry/vecmath.h"

#include <cstdint>
#include <vector>

namespace dispatcher::builtin {

// splitmix64's finaliser: a bijection on 64 bits with good avalanche.
inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Independent uniform numbers: a hash of four fixed coordinates and the dimension. For streams
// that are not pixels' samples (photons).
class WhiteNoise {
public:
  WhiteNoise(std::uint32_t x, std::uint32_t y, std::uint32_t sample, std::uint64_t seed)
      : key_(mix64(mix64(mix64(seed + 0x9e3779b97f4a7c15ULL) ^ ((std::uint64_t{x} << 32) | y)) ^
                   sample)) {}
  // Uniform in [0, 1).
  double get(std::uint32_t dimension) const {
    const std::uint64_t h = mix64(key_ ^ ((dimension + 1ULL) * 0xd1b54a32d192ed03ULL));
    return static_cast<double>(h >> 11) * 0x1.0p-53;
  }

private:
  std::uint64_t key_;
};

// An Owen scramble of 32 bits read as a binary fraction: bit k is flipped by a function of the
// seed and of the bits above it only, so every dyadic interval [j 2^-m, (j+1) 2^-m) maps onto
// another one whole. Applied to an index it permutes each aligned block of 2^m indices among
// itself and moves the block [0, 2^m) onto one aligned block.
std::uint32_t owen_scramble(std::uint32_t bits, std::uint32_t seed);

// Point `index` of the two-dimensional Sobol' sequence (a (0,2)-sequence: every aligned block
// of 2^m consecutive points has exactly one point in each dyadic box of area 2^-m), as 32-bit
// binary fractions.
std::uint32_t sobol_0(std::uint32_t index);
std::uint32_t sobol_1(std::uint32_t index);

// The samples of one pixel: a low-discrepancy sequence, the same for any split of the work.
// Dimensions come in pairs (2k, 2k+1): each pair is the two-dimensional Sobol' sequence with
// its own Owen scramble of the values and of the sample order, both hashed from (pixel, pair,
// seed). So every power-of-two prefix of a pixel's samples is stratified in every pair
// (exactly one point per dyadic box) and in every single dimension, the pairs are decorrelated
// from each other, and pixels are independent of their neighbours. Sample i never depends on
// how many samples the pixel gets: a render with fewer samples is a prefix of one with more.
// Callers put two-dimensional draws (pixel position, lens, directions, points on lights) on a
// pair 2k, 2k+1.
class PixelSampler {
public:
  PixelSampler(std::uint32_t x, std::uint32_t y, std::uint32_t sample, std::uint64_t seed);
  // Uniform in [0, 1).
  double get(std::uint32_t dimension) const;

private:
  std::uint64_t pixel_;
  std::uint32_t reversed_sample_;
  // The last pair drawn from, and its seeds: only a cache, the values are the same without.
  mutable std::uint32_t pair_ = ~0u;
  mutable std::uint32_t j_reversed_ = 0;
  mutable std::uint64_t values_ = 0;
};

// The same number without a sampler object.
inline double sample_uniform(std::uint32_t x, std::uint32_t y, std::uint32_t sample,
                             std::uint32_t dimension, std::uint64_t seed) {
  return PixelSampler(x, y, sample, seed).get(dimension);
}

// Where in a pixel a sample goes. The box filter (width 0) spreads samples uniformly over the
// pixel. A width w > 0 is Cycles' Blackman-Harris filter of that `filter_width` (by default
// 1.5): a Blackman-Harris window from w pixels before the pixel's centre to w after it (Cycles
// doubles the width it is given), importance sampled: offsets are drawn in proportion to the
// window (separately in x and y), so every sample keeps the weight 1 in its own pixel.
class PixelFilter {
public:
  explicit PixelFilter(double width = 0);
  bool is_box() const { return offsets_.empty(); }
  // The sample's position from the pixel's lower edge, for u uniform in [0, 1).
  double offset(double u) const;

private:
  std::vector<double> offsets_;  // the window's inverse distribution at equal steps of u
};

// Concentric mapping of the unit square to the unit disk (Shirley and Chiu).
void sample_disk(double u1, double u2, double& dx, double& dy);

// Cosine-weighted direction about unit normal n.
Vec3 sample_cosine_hemisphere(Vec3 n, double u1, double u2);

// Two unit vectors completing n to an orthonormal basis (Duff et al. 2017).
void orthonormal_basis(Vec3 n, Vec3& s, Vec3& t);

}  // namespace dispatcher::builtin
