// Random numbers as pure functions: every value is a hash of (pixel x, pixel y, sample index,
// dimension, seed) and nothing else -- not of the rank, thread, bucket or order of work. Any
// split of an image into tiles and sample ranges therefore reproduces the same pixels.
#pragma once

#include <cstdint>

#include "adapters/builtin/geometry/vecmath.h"

namespace dispatcher::builtin {

// splitmix64's finaliser: a bijection on 64 bits with good avalanche.
inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// The random stream of one sample of one pixel. Constructing it hashes the four fixed
// coordinates once; get(dim) adds the fifth.
class PixelSampler {
public:
  PixelSampler(std::uint32_t x, std::uint32_t y, std::uint32_t sample, std::uint64_t seed)
      : key_(mix64(mix64(mix64(seed + 0x9e3779b97f4a7c15ULL) ^
                         ((std::uint64_t{x} << 32) | y)) ^ sample)) {}
  // Uniform in [0, 1).
  double get(std::uint32_t dimension) const {
    const std::uint64_t h = mix64(key_ ^ ((dimension + 1ULL) * 0xd1b54a32d192ed03ULL));
    return static_cast<double>(h >> 11) * 0x1.0p-53;
  }

private:
  std::uint64_t key_;
};

// The same number without a sampler object.
inline double sample_uniform(std::uint32_t x, std::uint32_t y, std::uint32_t sample,
                             std::uint32_t dimension, std::uint64_t seed) {
  return PixelSampler(x, y, sample, seed).get(dimension);
}

// Concentric mapping of the unit square to the unit disk (Shirley and Chiu).
void sample_disk(double u1, double u2, double& dx, double& dy);

// Cosine-weighted direction about unit normal n.
Vec3 sample_cosine_hemisphere(Vec3 n, double u1, double u2);

// Two unit vectors completing n to an orthonormal basis (Duff et al. 2017).
void orthonormal_basis(Vec3 n, Vec3& s, Vec3& t);

}  // namespace dispatcher::builtin
