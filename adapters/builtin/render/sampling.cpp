#include "adapters/builtin/render/sampling.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace dispatcher::builtin {

namespace {

struct ByteReversal {
  std::array<std::uint32_t, 256> table{};
  constexpr ByteReversal() {
    for (std::uint32_t v = 0; v < 256; ++v) {
      for (int bit = 0; bit < 8; ++bit) table[v] |= ((v >> bit) & 1u) << (7 - bit);
    }
  }
};
constexpr ByteReversal kReversed;

std::uint32_t reverse_bits(std::uint32_t v) {
  return (kReversed.table[v & 0xff] << 24) | (kReversed.table[(v >> 8) & 0xff] << 16) |
         (kReversed.table[(v >> 16) & 0xff] << 8) | kReversed.table[v >> 24];
}

// The Owen scramble on reversed bits, where the most significant bit of the fraction is bit 0:
// each step changes bit k by a function of bits 0..k-1 only -- adding a constant (carries move
// up), multiplying by an odd number, v ^= v * even (the product's bit k depends on the bits
// below k). Their composition is a nested scramble, its flips drawn from the seed.
std::uint32_t scramble_reversed(std::uint32_t v, std::uint32_t seed) {
  v += seed;
  v ^= v * 0x6a09e666u;
  v *= (seed >> 7) | 1u;
  v ^= v * 0x9e3779b8u;
  return v;
}

// The second Sobol' dimension on reversed bits: point j's value, reversed, from j reversed.
// Its generator matrix is Pascal's triangle mod 2 (the column of index bit k is the column of
// bit k-1 xor itself shifted by one); the product with an index is the xor of the columns of
// its set bits, read here a byte at a time.
struct Sobol1Tables {
  std::array<std::array<std::uint32_t, 256>, 4> byte{};
  constexpr Sobol1Tables() {
    std::uint32_t column[32]{};  // of index bit k, as a fraction (bit 31 the first digit)
    column[0] = 1u << 31;
    for (int k = 1; k < 32; ++k) column[k] = column[k - 1] ^ (column[k - 1] >> 1);
    for (int b = 0; b < 4; ++b) {
      for (std::uint32_t v = 0; v < 256; ++v) {
        for (int bit = 0; bit < 8; ++bit) {
          // Bit `bit` of byte b of the reversed index is index bit 31 - (8b + bit); the
          // column goes into the result reversed.
          if (!(v & (1u << bit))) continue;
          std::uint32_t c = column[31 - (8 * b + bit)], reversed = 0;
          for (int i = 0; i < 32; ++i) reversed |= ((c >> i) & 1u) << (31 - i);
          byte[b][v] ^= reversed;
        }
      }
    }
  }
};
constexpr Sobol1Tables kSobol1;

std::uint32_t sobol_1_reversed(std::uint32_t r) {
  return kSobol1.byte[0][r & 0xff] ^ kSobol1.byte[1][(r >> 8) & 0xff] ^
         kSobol1.byte[2][(r >> 16) & 0xff] ^ kSobol1.byte[3][r >> 24];
}

}  // namespace

std::uint32_t owen_scramble(std::uint32_t bits, std::uint32_t seed) {
  return reverse_bits(scramble_reversed(reverse_bits(bits), seed));
}

std::uint32_t sobol_0(std::uint32_t index) { return reverse_bits(index); }

std::uint32_t sobol_1(std::uint32_t index) {
  return reverse_bits(sobol_1_reversed(reverse_bits(index)));
}

PixelSampler::PixelSampler(std::uint32_t x, std::uint32_t y, std::uint32_t sample,
                           std::uint64_t seed)
    : pixel_(mix64(mix64(seed + 0x9e3779b97f4a7c15ULL) ^ ((std::uint64_t{x} << 32) | y))),
      reversed_sample_(reverse_bits(sample)) {}

namespace {

// A pair's seeds depend on the pixel and the pair alone, and a pixel's samples are drawn one
// after another: each thread keeps the seeds of the first pairs of the pixel it draws for.
// Only a cache: the seeds are the same without it.
struct PairSeeds {
  static constexpr std::uint32_t kPairs = 32;  // a path of 8 bounces uses pairs 0 to 27
  std::uint64_t pixel = 0;                     // whose seeds these are
  std::uint32_t known = 0;                     // bit k: pair k's are filled in
  std::uint64_t order[kPairs], values[kPairs];
};
thread_local PairSeeds t_seeds;

std::uint64_t order_seed(std::uint64_t pixel, std::uint32_t pair) {
  return mix64(pixel ^ ((pair + 1ULL) * 0xd1b54a32d192ed03ULL));
}

}  // namespace

double PixelSampler::get(std::uint32_t dimension) const {
  const std::uint32_t pair = dimension / 2;
  if (pair != pair_) {  // draws come in pairs: the second one reuses the first's work
    // Three 32-bit seeds per pair: the sample order and each value's scramble.
    std::uint64_t order;
    if (pair < PairSeeds::kPairs) {
      PairSeeds& seeds = t_seeds;
      if (seeds.pixel != pixel_) {
        seeds.pixel = pixel_;
        seeds.known = 0;
      }
      if (!(seeds.known >> pair & 1u)) {
        seeds.order[pair] = order_seed(pixel_, pair);
        seeds.values[pair] = mix64(seeds.order[pair]);
        seeds.known |= 1u << pair;
      }
      order = seeds.order[pair];
      values_ = seeds.values[pair];
    } else {
      order = order_seed(pixel_, pair);
      values_ = mix64(order);
    }
    // The pair's index j = owen_scramble(sample), here still reversed.
    j_reversed_ = scramble_reversed(reversed_sample_, static_cast<std::uint32_t>(order));
    pair_ = pair;
  }
  // Dimension 0 of the sequence is j reversed, so its value reversed is j itself.
  const bool first = dimension % 2 == 0;
  const std::uint32_t value_reversed =
      first ? reverse_bits(j_reversed_) : sobol_1_reversed(j_reversed_);
  const auto seed = static_cast<std::uint32_t>(first ? values_ : values_ >> 32);
  const std::uint32_t bits = reverse_bits(scramble_reversed(value_reversed, seed));
  // The 32 bits of the sequence, then 21 more from the hash so that every double in [0, 1)
  // can occur.
  return (static_cast<double>(bits) +
          static_cast<double>((values_ >> (first ? 11 : 43)) & 0x1fffff) * 0x1.0p-21) *
         0x1.0p-32;
}

void sample_disk(double u1, double u2, double& dx, double& dy) {
  const double a = 2 * u1 - 1, b = 2 * u2 - 1;
  if (a == 0 && b == 0) {
    dx = dy = 0;
    return;
  }
  double r, phi;
  if (std::abs(a) > std::abs(b)) {
    r = a;
    phi = (std::numbers::pi / 4) * (b / a);
  } else {
    r = b;
    phi = (std::numbers::pi / 2) - (std::numbers::pi / 4) * (a / b);
  }
  dx = r * std::cos(phi);
  dy = r * std::sin(phi);
}

void orthonormal_basis(Vec3 n, Vec3& s, Vec3& t) {
  const double sign = std::copysign(1.0, n.z);
  const double a = -1 / (sign + n.z);
  const double b = n.x * n.y * a;
  s = {1 + sign * n.x * n.x * a, sign * b, -sign * n.x};
  t = {b, sign + n.y * n.y * a, -n.y};
}

Vec3 sample_cosine_hemisphere(Vec3 n, double u1, double u2) {
  double dx, dy;
  sample_disk(u1, u2, dx, dy);
  const double dz = std::sqrt(std::max(0.0, 1 - dx * dx - dy * dy));
  Vec3 s, t;
  orthonormal_basis(n, s, t);
  return s * dx + t * dy + n * dz;
}

PixelFilter::PixelFilter(double width) {
  if (!(width > 0)) return;
  // The window on [0, 1] and its integral from 0, which rises from 0 to a0.
  constexpr double a0 = 0.35875, a1 = 0.48829, a2 = 0.14128, a3 = 0.01168;
  constexpr double w = 2 * std::numbers::pi;
  auto cdf = [&](double t) {
    return (a0 * t - a1 * std::sin(w * t) / w + a2 * std::sin(2 * w * t) / (2 * w) -
            a3 * std::sin(3 * w * t) / (3 * w)) /
           a0;
  };
  constexpr int kSteps = 512;
  offsets_.resize(kSteps + 1);
  for (int i = 0; i <= kSteps; ++i) {
    const double u = static_cast<double>(i) / kSteps;
    double lo = 0, hi = 1;
    for (int k = 0; k < 60; ++k) (cdf(0.5 * (lo + hi)) < u ? lo : hi) = 0.5 * (lo + hi);
    offsets_[i] = 0.5 + (lo + hi - 1) * width;  // the window spans 2 * width
  }
}

double PixelFilter::offset(double u) const {
  const double at = u * (offsets_.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(at), offsets_.size() - 2);
  const double f = at - static_cast<double>(i);
  return offsets_[i] + f * (offsets_[i + 1] - offsets_[i]);
}

}  // namespace dispatcher::builtin
