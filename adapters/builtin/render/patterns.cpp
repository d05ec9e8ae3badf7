#include "adapters/builtin/render/patterns.h"

#include "adapters/builtin/render/image_map.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <utility>

namespace dispatcher::builtin {

namespace {

// The checker's nudge before floor(): POV-Ray's, measured (a plane at y = -5e-11 keeps the
// colours of y = 0, one at -2e-10 swaps them).
constexpr double kSmallTolerance = 1e-10;
// normal { }: the slope is estimated as POV-Ray does, from the pattern's values at the four
// corners of a regular tetrahedron of radius `accuracy` (the normal's; default 0.02) around
// the point in pattern space, and the normal leans against it by 2/15 of the bump size.
// Measured from POV-Ray's linear (16-bit) images of a flat `gradient x` normal lit from above
// and from the side: the lean's tangent is 0.1333 times the bump size for sizes from 0.5 to 10
// (and for onion, boxed, planar and marble). Where the ramp wraps (at x = 0), the normal turns
// over for 0.0189 before the wrap and leans the other way, by 46.6 degrees, for 0.0094 after
// it: so one corner lies 0.0189 ahead along +x (and 1/3 down), two 0.0094 behind (and 1/3
// down), the fourth straight up, and the whole sum, across the surface or not, tilts it.
constexpr double kSlopeScale = 2.0 / 15.0;
constexpr double kRoot2 = 1.4142135623730951, kRoot6 = 2.449489742783178;
constexpr Vec3 kTetrahedron[4] = {{2 * kRoot2 / 3, -1.0 / 3, 0},
                                  {-kRoot2 / 3, -1.0 / 3, kRoot6 / 3},
                                  {-kRoot2 / 3, -1.0 / 3, -kRoot6 / 3},
                                  {0, 1, 0}};

// POV-Ray's wave step for a pattern's value: fmod(v f + phase, 1.00001) for a frequency f
// other than 0 (quilted has 0 unless given one: its value is used as it is), and negatives
// wrapped into [0, 1).
double wrap_value(double v, double frequency, double phase) {
  if (frequency != 0) v = std::fmod(v * frequency + phase, 1.00001);
  if (v < 0) v -= std::floor(v);
  return v;
}

RGBFT mix(const RGBFT& a, const RGBFT& b, double wa, double wb) {
  return {a.rgb * wa + b.rgb * wb, a.filter * wa + b.filter * wb,
          a.transmit * wa + b.transmit * wb};
}

RGBFT color_map_at(const std::vector<ColorMapEntry>& map, double v) {
  if (map.empty()) return {Color(v), 0, 0};  // POV-Ray's default map: black to white
  if (v <= map.front().value) return map.front().colour;
  if (v >= map.back().value) return map.back().colour;  // of entries at the same value, the last
  for (std::size_t i = 1; i < map.size(); ++i) {
    if (v <= map[i].value) {
      const double span = map[i].value - map[i - 1].value;
      if (span <= 0) return map[i].colour;
      const double w = (v - map[i - 1].value) / span;
      return mix(map[i - 1].colour, map[i].colour, 1 - w, w);
    }
  }
  return map.back().colour;
}

double decode(float raw, const ImageMap& img, const ColorSpace& space) {
  double v = raw;
  if (!space.gamma_correction || img.linear_file) return v;
  if (img.gamma) {
    v = v > 0 ? std::pow(v, *img.gamma) : v;
  } else {
    v = v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);  // PNG & co.: sRGB
  }
  return space.assumed_gamma == 1 || v <= 0 ? v : std::pow(v, 1 / space.assumed_gamma);
}

RGBFT texel(const Pigment& pg, int x, int y, const ColorSpace& space) {
  const ImageMap& img = *pg.image;
  const float* px = &img.rgba[(static_cast<std::size_t>(y) * img.width + x) * 4];
  RGBFT c;
  c.rgb = {decode(px[0], img, space), decode(px[1], img, space), decode(px[2], img, space)};
  c.transmit = img.has_alpha ? 1.0 - px[3] : 0.0;
  c.transmit += pg.image_transmit_all;
  c.filter = pg.image_filter_all;
  return c;
}

// The pixels that make up the value at continuous image coordinates, with their weights:
// the nearest pixel, or the four around the point (POV-Ray's layout: bilinear or by
// normalised distance). Pixels outside the image wrap, or with `once` are the edge's.
struct ImageSamples {
  int count = 0;
  int x[4] = {}, y[4] = {};
  double weight[4] = {};
};

ImageSamples image_samples(const Pigment& pg, double xc, double yc) {
  const ImageMap& img = *pg.image;
  const int w = img.width, h = img.height;
  auto wrap_index = [](double v, int n) {
    double r = std::fmod(v, static_cast<double>(n));
    if (r < 0) r += n;
    return std::clamp(static_cast<int>(r), 0, n - 1);
  };
  ImageSamples s;
  auto add = [&](double x, double y, double weight) {
    if (pg.once) {
      s.x[s.count] = x < 0 ? 0 : x >= w ? w - 1 : static_cast<int>(x);
      s.y[s.count] = y < 0 ? 0 : y >= h ? h - 1 : static_cast<int>(y);
    } else {
      s.x[s.count] = wrap_index(x, w);
      s.y[s.count] = wrap_index(y, h);
    }
    s.weight[s.count++] = weight;
  };
  if (pg.interpolate == 0) {
    add(xc, yc, 1);
    return s;
  }
  xc += 0.5;
  yc += 0.5;
  const int ix = static_cast<int>(xc), iy = static_cast<int>(yc);
  const double p = xc - ix, q = yc - iy;
  double f[4];
  if (pg.interpolate == 2) {
    f[0] = p * q;
    f[1] = (1 - p) * q;
    f[2] = p * (1 - q);
    f[3] = (1 - p) * (1 - q);
  } else {  // 4: normalised distance
    const double w0 = 1 / ((1 - p) * (1 - p) + (1 - q) * (1 - q)),
                 w1 = 1 / (p * p + (1 - q) * (1 - q));
    const double w2 = 1 / ((1 - p) * (1 - p) + q * q), w3 = 1 / (p * p + q * q);
    const double sum = w0 + w1 + w2 + w3;
    f[0] = w0 / sum;
    f[1] = w1 / sum;
    f[2] = w2 / sum;
    f[3] = w3 / sum;
    for (double& x : f)
      if (!std::isfinite(x)) x = 0;
  }
  add(ix, iy, f[0]);
  add(ix - 1, iy, f[1]);
  add(ix, iy - 1, f[2]);
  add(ix - 1, iy - 1, f[3]);
  return s;
}

// The colour at continuous image coordinates.
RGBFT image_at(const Pigment& pg, double xc, double yc, const ColorSpace& space) {
  const ImageSamples s = image_samples(pg, xc, yc);
  RGBFT out{Color(0), 0, 0};
  for (int i = 0; i < s.count; ++i)
    out = mix(out, texel(pg, s.x[i], s.y[i], space), 1, s.weight[i]);
  return out;
}

// The angle about y from +x towards +z, over a full turn: in [0, 1).
double turn_about_y(double x, double z) {
  double a = std::atan2(z, x) / (2 * std::numbers::pi);
  return a < 0 ? a + 1 : a;
}

}  // namespace

bool image_place(const Pigment& pg, Vec3 p, double& xc, double& yc) {
  const ImageMap& img = *pg.image;
  const double w = img.width, h = img.height;
  double u = 0, v = 0;
  switch (pg.map_type) {
    case 1: {  // spherical: longitude across, latitude up (the image's top at +y)
      const double len = length(p);
      if (len == 0) return false;
      const bool pole = p.x == 0 && p.z == 0;
      u = pole ? 0 : turn_about_y(p.x, p.z) * w;
      v = (0.5 + std::asin(std::clamp(p.y / len, -1.0, 1.0)) / std::numbers::pi) * h;
      break;
    }
    case 2: {  // cylindrical: the angle about y across, y up (one copy from 0 to 1)
      if (pg.once && (p.y < 0 || p.y > 1)) return false;
      if (p.x == 0 && p.z == 0) return false;
      v = std::fmod(p.y * h, h);
      u = turn_about_y(p.x, p.z) * w;
      break;
    }
    case 5: {  // torus of major radius 1 about y: the angle about y across, the one about
               // the tube up (from its inside edge, turning up through the outside)
      const double ring = std::sqrt(p.x * p.x + p.z * p.z);
      if (ring == 0) return false;
      u = turn_about_y(p.x, p.z) * w;
      const double r = ring - 1, tube = std::sqrt(r * r + p.y * p.y);
      double phi = tube == 0 ? 0 : std::acos(std::clamp(-r / tube, -1.0, 1.0));
      if (p.y > 0) phi = 2 * std::numbers::pi - phi;
      v = phi / (2 * std::numbers::pi) * h;
      break;
    }
    default:  // planar: x across the image, y up it; the unit square holds one copy
      if (pg.once && (p.x < 0 || p.x > 1 || p.y < 0 || p.y > 1)) return false;
      u = std::fmod(p.x * w, w);
      v = std::fmod(p.y * h, h);
      break;
  }
  u += 1e-10;
  v += 1e-10;
  if (pg.once && (u >= w || v >= h || u < 0 || v < 0)) return false;
  auto wrap = [](double a, double n) {
    a = std::fmod(a, n);
    return a < 0 ? a + n : a;
  };
  xc = wrap(u, w);
  yc = wrap(-v, h);  // the image's rows run down
  return true;
}

namespace {

// Gradient noise (Perlin's improved noise) on our own hash of the lattice point, in [0, 1]
// with 0.5 the mean. It has the properties POV-Ray documents for its noise (smooth, about
// one feature per unit, values spread over [0, 1]) but not its tables: patterns built on it
// look like POV-Ray's but differ pixel for pixel.
std::uint32_t hash3(std::int64_t x, std::int64_t y, std::int64_t z, std::uint32_t salt = 0) {
  std::uint64_t h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
                    static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4Full ^
                    static_cast<std::uint64_t>(z) * 0x165667B19E3779F9ull ^
                    (salt * 0x27D4EB2F165667C5ull);
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return static_cast<std::uint32_t>(h >> 16);
}

double grad(std::uint32_t h, double x, double y, double z) {
  switch (h % 12) {
    case 0:
      return x + y;
    case 1:
      return -x + y;
    case 2:
      return x - y;
    case 3:
      return -x - y;
    case 4:
      return x + z;
    case 5:
      return -x + z;
    case 6:
      return x - z;
    case 7:
      return -x - z;
    case 8:
      return y + z;
    case 9:
      return -y + z;
    case 10:
      return y - z;
    default:
      return -y - z;
  }
}

double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }
double lerp(double t, double a, double b) { return a + t * (b - a); }

double noise(Vec3 p, std::uint32_t salt = 0) {
  const double fx = std::floor(p.x), fy = std::floor(p.y), fz = std::floor(p.z);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy),
             iz = static_cast<std::int64_t>(fz);
  const double x = p.x - fx, y = p.y - fy, z = p.z - fz;
  const double u = fade(x), v = fade(y), w = fade(z);
  auto g = [&](int a, int b, int c) {
    return grad(hash3(ix + a, iy + b, iz + c, salt), x - a, y - b, z - c);
  };
  const double r =
      lerp(w, lerp(v, lerp(u, g(0, 0, 0), g(1, 0, 0)), lerp(u, g(0, 1, 0), g(1, 1, 0))),
           lerp(v, lerp(u, g(0, 0, 1), g(1, 0, 1)), lerp(u, g(0, 1, 1), g(1, 1, 1))));
  return std::clamp(0.5 + 0.5 * r, 0.0, 1.0);
}

// Vector noise in [-1, 1]^3: three independent noises.
Vec3 vnoise(Vec3 p) { return {2 * noise(p, 1) - 1, 2 * noise(p, 2) - 1, 2 * noise(p, 3) - 1}; }

// POV-Ray's turbulence: the point displaced by the sum of vector noise over the octaves.
Vec3 turbulent(const Pigment& pg, Vec3 p) {
  if (pg.turbulence.x == 0 && pg.turbulence.y == 0 && pg.turbulence.z == 0) return p;
  Vec3 sum{0, 0, 0};
  double scale = 1, amp = 1;
  for (int i = 0; i < pg.octaves; ++i) {
    sum = sum + vnoise(p * scale) * amp;
    scale *= pg.lambda;
    amp *= pg.omega;
  }
  return p + Vec3(sum.x * pg.turbulence.x, sum.y * pg.turbulence.y, sum.z * pg.turbulence.z);
}

// f(noise) summed over the octaves, each lambda times finer and omega times weaker.
template <class F>
double octave_sum(Vec3 p, int octaves, double omega, double lambda, F f) {
  double sum = 0, scale = 1, amp = 1;
  for (int i = 0; i < octaves; ++i) {
    sum += f(noise(p * scale)) * amp;
    scale *= lambda;
    amp *= omega;
  }
  return sum;
}

// Scalar turbulence in [0, ~2): the octaves of |noise| summed.
double turbulence_sum(Vec3 p, int octaves, double omega, double lambda) {
  return octave_sum(p, octaves, omega, lambda, [](double n) { return std::abs(2 * n - 1); });
}

}  // namespace

double turbulence_value(Vec3 p, int octaves, double omega, double lambda) {
  return octave_sum(p, octaves, omega, lambda, [](double n) { return n; });
}

namespace {

// The crackle pattern: one random point per unit cell; `form` weighs the distances to the
// nearest three (POV-Ray's default <-1, 1, 0>: the second nearest minus the nearest),
// measured in the Minkowski `metric` M ((|dx|^M + |dy|^M + |dz|^M)^(1/M); 2 is Euclid's), each
// with `offset` added in that metric (as if it were a fourth coordinate).
double crackle(Vec3 p, Vec3 form, double metric, double offset) {
  const double fx = std::floor(p.x), fy = std::floor(p.y), fz = std::floor(p.z);
  double d[3] = {1e30, 1e30, 1e30};
  for (int a = -1; a <= 1; ++a)
    for (int b = -1; b <= 1; ++b)
      for (int c = -1; c <= 1; ++c) {
        const auto cx = static_cast<std::int64_t>(fx) + a, cy = static_cast<std::int64_t>(fy) + b,
                   cz = static_cast<std::int64_t>(fz) + c;
        const std::uint32_t h = hash3(cx, cy, cz, 7);
        const Vec3 q(double(cx) + (h & 0x3ff) / 1024.0, double(cy) + ((h >> 10) & 0x3ff) / 1024.0,
                     double(cz) + ((h >> 20) & 0x3ff) / 1024.0);
        const Vec3 v = q - p;
        double dist = metric == 2 ? dot(v, v)
                      : metric == 1
                          ? std::abs(v.x) + std::abs(v.y) + std::abs(v.z)
                          : std::pow(std::abs(v.x), metric) + std::pow(std::abs(v.y), metric) +
                                std::pow(std::abs(v.z), metric);
        for (double& slot : d) {
          if (dist < slot) std::swap(dist, slot);
        }
      }
  for (double& slot : d) {
    if (offset != 0) slot += metric == 1 ? offset : std::pow(offset, metric);
    slot = metric == 2 ? std::sqrt(slot) : metric == 1 ? slot : std::pow(slot, 1 / metric);
  }
  return form.x * d[0] + form.y * d[1] + form.z * d[2];
}

// Ripples and waves: concentric waves from `centres` fixed centres in the unit cube
// (POV-Ray's number_of_waves, 10 by default).
double ripples(Vec3 p, bool waves, int centres) {
  double sum = 0, weights = 0;
  for (int k = 0; k < centres; ++k) {
    const std::uint32_t h = hash3(k, 0, 0, 11);
    const Vec3 c((h & 0x3ff) / 1024.0, ((h >> 10) & 0x3ff) / 1024.0, ((h >> 20) & 0x3ff) / 1024.0);
    const double d = length(p - c);
    const double weight = waves ? 1 / (1 + d) : 1;  // waves: nearer centres count more
    sum += weight * std::cos(2 * std::numbers::pi * d);
    weights += weight;
  }
  return std::clamp(0.5 + 0.5 * sum / weights, 0.0, 1.0);
}

// Quilted (POV-Ray's form): in each unit cube the offset v from its centre, and the cubic
// through 0, control0, control1, 1 at t = |v|, scaled by 2 / sqrt(3) (so that a corner of the
// cube would read 1 with the identity curve).
struct Quilt {
  Vec3 offset;
  double cubic;
};
Quilt quilt(Vec3 p, double c0, double c1) {
  const Vec3 v(p.x - std::floor(p.x) - 0.5, p.y - std::floor(p.y) - 0.5,
               p.z - std::floor(p.z) - 0.5);
  const double t = length(v), it = 1 - t;
  return {v, (t * t * t + 3 * t * it * it * c0 + 3 * t * t * it * c1) * (2 / std::sqrt(3.0))};
}

// The quilted value: the mean of |v|'s coordinates times the cubic.
double quilted(Vec3 p, double c0, double c1) {
  const Quilt q = quilt(p, c0, c1);
  return (std::abs(q.offset.x) + std::abs(q.offset.y) + std::abs(q.offset.z)) / 3 * q.cubic;
}

// Mandel and julia: z <- z^exponent + c from z = (x, y); the value is the iteration (from 0)
// after which |z| first exceeds 2, over the most iterations; 1 where it never does.
double fractal(const Pigment& pg, double zr, double zi, double cr, double ci) {
  const int n = pg.max_iterations;
  for (int i = 0; i < n; ++i) {
    double pr = zr, pi = zi;
    for (int k = 1; k < pg.fractal_exponent; ++k) {
      const double r = pr * zr - pi * zi;
      pi = pr * zi + pi * zr;
      pr = r;
    }
    zr = pr + cr;
    zi = pi + ci;
    if (zr * zr + zi * zi > 4) return static_cast<double>(i) / n;
  }
  return 1;
}

// 0 at the integers, 1 half way between them, linear in between.
double triangle_wave(double v) {
  const double f = v - std::floor(v);
  return f >= 0.5 ? 2 * (1 - f) : 2 * f;
}

// The pattern's own value at p (pattern space, turbulence applied), before frequency, phase
// and wave.
double raw_value(const Pigment& pg, Vec3 p) {
  using P = Pigment::Pattern;
  constexpr double kTwoPi = 2 * std::numbers::pi;
  switch (pg.pattern) {
    case P::Gradient:
      return dot(p, pg.gradient);
    case P::Bozo:
      return noise(p);
    case P::Dents: {
      const double n = noise(p);
      return n * n * n;
    }
    case P::Granite: {
      double sum = 0, freq = 1;
      for (int i = 0; i < 6; ++i) {
        sum += std::abs(noise(p * (4 * freq)) - 0.5) * 2 / freq;
        freq *= 2;
      }
      return std::clamp(sum / 2, 0.0, 1.0);
    }
    case P::Marble:
      return p.x;
    case P::Wood:
      return std::sqrt(p.x * p.x + p.y * p.y);
    case P::Agate: {
      const double t = turbulence_sum(p, pg.octaves, pg.omega, pg.lambda);
      const double v = 0.5 * (1 + std::sin(kTwoPi * (p.z + pg.agate_turb * t)));
      return std::pow(v, 0.77);
    }
    case P::Wrinkles: {
      const double t = turbulence_sum(p, 10, 0.5, 2);
      return std::clamp(t / 2, 0.0, 1.0);
    }
    case P::Crackle:
      return crackle(p, pg.crackle_form, pg.crackle_metric, pg.crackle_offset);
    case P::Leopard: {
      const double v = (std::sin(p.x) + std::sin(p.y) + std::sin(p.z)) / 3;
      return v * v;
    }
    case P::Radial: {
      // 0 at +x, a quarter at -z, a half at -x, three quarters at +z (POV-Ray's documentation).
      if (std::abs(p.x) < 1e-10 && std::abs(p.z) < 1e-10) return 0.25;
      const double v = std::atan2(-p.z, p.x) / kTwoPi;
      return v < 0 ? v + 1 : v;
    }
    case P::Ripples:
      return ripples(p, false, pg.wave_sources);
    case P::Waves:
      return ripples(p, true, pg.wave_sources);
    case P::Onion:  // POV-Ray's wraps at 1 itself, so a sphere of radius 1 reads 0 or 1
      return std::fmod(length(p), 1.0);
    case P::Spherical:
      return std::max(0.0, 1 - length(p));
    case P::Cylindrical:
      return std::max(0.0, 1 - std::sqrt(p.x * p.x + p.z * p.z));
    case P::Planar:
      return std::max(0.0, 1 - std::abs(p.y));
    case P::Boxed:
      return std::max(0.0, 1 - std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}));
    case P::Function:
      return (*pg.function)(p);
    case P::Spiral1:
    case P::Spiral2: {
      const double r = std::sqrt(p.x * p.x + p.y * p.y);
      // The arms turn from -y (measured: POV-Ray's value is z + r + arms * (angle from -y) / 2pi).
      double a = std::atan2(p.y, p.x) / kTwoPi + 0.25;
      if (a < 0) a += 1;
      const double arms = p.z + r + a * pg.spiral_arms;
      // spiral2 (POV-Ray's documented pair of spirals turning both ways): the triangle waves
      // of the radius and of spiral1's value, summed.
      if (pg.pattern == P::Spiral2) return triangle_wave(r) + triangle_wave(arms);
      return arms;
    }
    case P::Quilted:
      return quilted(p, pg.control0, pg.control1);
    case P::Mandel:
      return fractal(pg, p.x, p.y, p.x, p.y);
    case P::Julia:
      return fractal(pg, p.x, p.y, pg.julia_re, pg.julia_im);
    default:
      return 0;
  }
}

double apply_wave(const Pigment& pg, double v) {
  switch (pg.wave) {
    case Wave::Ramp:
      return v;
    case Wave::Triangle:
      return triangle_wave(v);
    case Wave::Sine:
      return 0.5 + 0.5 * std::sin(2 * std::numbers::pi * v);
    case Wave::Scallop:
      return std::abs(std::sin(std::numbers::pi * v));
    case Wave::Cubic:
      return v * v * (3 - 2 * v);
    case Wave::Poly:
      return std::pow(std::max(v, 0.0), pg.wave_exponent);
  }
  return v;
}

}  // namespace

double pattern_value(const Pigment& pg, Vec3 p) {
  using P = Pigment::Pattern;
  const Vec3 q = turbulent(pg, p);
  double v = raw_value(pg, q);
  if (pg.pattern == P::Gradient && v > 1) v = std::fmod(v, 1.0);
  v = wrap_value(v, pg.frequency, pg.phase);
  return apply_wave(pg, v);
}

namespace {

// Brick: rows of brick_size.y along y, the bricks of even rows offset by half a brick along
// z and those of odd rows by half a brick along x; the last `mortar` of each brick along
// each axis is mortar (entry 0). As in POV-Ray every coordinate is first moved on by the
// mortar and 1e-10, so each joint is closed and ends 1e-10 before the multiple of the size
// (a face that lies on a joint's edge, as a box's often does, shows what POV-Ray shows).
std::size_t brick_index(const Pigment& pg, Vec3 p) {
  const Vec3 size = pg.brick_size;
  const double m = pg.mortar, shift = m + kSmallTolerance;
  const Vec3 q(p.x + shift, p.y + shift, p.z + shift);
  auto frac = [](double v) { return v - std::floor(v); };
  auto in_mortar = [&](double v, double extent, double offset) {
    return frac(v / extent + offset) <= m / extent;
  };
  if (in_mortar(q.y, size.y, 0)) return 0;
  const bool even = frac(q.y / size.y * 0.5) <= 0.5;
  if (in_mortar(q.x, size.x, even ? 0 : 0.5) || in_mortar(q.z, size.z, even ? 0.5 : 0)) return 0;
  return 1;
}

// Hexagon: hexagons of unit side in the x-z plane, flat along x, one centred at the origin;
// the one centred at (1.5 i, sqrt(3) (j + i / 2)) shows entry (j + 2 i) mod 3.
std::size_t hexagon_index(Vec3 p) {
  const double s3 = std::sqrt(3.0);
  const double fi = std::floor(p.x / 1.5);
  double best = 1e300;
  long long bi = 0, bj = 0;
  for (double i = fi; i <= fi + 1; i += 1) {
    const double j = std::round(p.z / s3 - i / 2);
    for (double jj = j - 1; jj <= j + 1; jj += 1) {
      const double dx = p.x - 1.5 * i, dz = p.z - s3 * (jj + i / 2);
      const double d = dx * dx + dz * dz;
      if (d < best) {
        best = d;
        bi = static_cast<long long>(i);
        bj = static_cast<long long>(jj);
      }
    }
  }
  const long long k = (bj + 2 * bi) % 3;
  return static_cast<std::size_t>(k < 0 ? k + 3 : k);
}

}  // namespace

std::size_t list_index(const Pigment& pg, Vec3 p) {
  p = turbulent(pg, p);
  switch (pg.pattern) {
    case Pigment::Pattern::Brick:
      return brick_index(pg, p);
    case Pigment::Pattern::Hexagon:
      return hexagon_index(p);
    default: {
      const long long v = static_cast<long long>(std::floor(p.x + kSmallTolerance) +
                                                 std::floor(p.y + kSmallTolerance) +
                                                 std::floor(p.z + kSmallTolerance));
      return (v & 1) ? 1 : 0;
    }
  }
}

RGBFT evaluate_pigment(const Pigment& pg, Vec3 p, const ColorSpace& space) {
  switch (pg.pattern) {
    case Pigment::Pattern::Solid:
      return {pg.rgb, pg.filter, pg.transmit};
    case Pigment::Pattern::Checker:
    case Pigment::Pattern::Brick:
    case Pigment::Pattern::Hexagon: {
      const Pigment& sub = pg.checker[list_index(pg, p)];
      return evaluate_pigment(sub, sub.transform.inv.point(p), space);
    }
    case Pigment::Pattern::Average: {
      RGBFT sum{Color(0), 0, 0};
      double total = 0;
      for (const PigmentMapEntry& e : pg.pigment_map) total += e.value;
      if (total == 0) return sum;
      for (const PigmentMapEntry& e : pg.pigment_map) {
        const RGBFT c = evaluate_pigment(e.pigment, e.pigment.transform.inv.point(p), space);
        sum = mix(sum, c, 1, e.value / total);
      }
      return sum;
    }
    default: {  // the valued patterns
      const double v = pattern_value(pg, p);
      if (!pg.pigment_map.empty()) {
        const auto [i, w] = map_place(pg.pigment_map, v);
        const Pigment& hi = pg.pigment_map[i].pigment;
        const RGBFT b = evaluate_pigment(hi, hi.transform.inv.point(p), space);
        if (w >= 1 || i == 0) return b;
        const Pigment& lo = pg.pigment_map[i - 1].pigment;
        return mix(evaluate_pigment(lo, lo.transform.inv.point(p), space), b, 1 - w, w);
      }
      return color_map_at(pg.color_map, v);
    }
    case Pigment::Pattern::ImageMap: {
      double u, v;
      if (!image_place(pg, turbulent(pg, p), u, v)) return {Color(1), 0, 1};
      return image_at(pg, u, v, space);
    }
  }
  return {};
}

namespace {
// Linear part of m applied to v transposed: what a normal goes through when points go through
// the inverse of m.
Vec3 transpose_times(const Matrix34& m, Vec3 v) {
  const auto& a = m.m;
  return {a[0][0] * v.x + a[1][0] * v.y + a[2][0] * v.z,
          a[0][1] * v.x + a[1][1] * v.y + a[2][1] * v.z,
          a[0][2] * v.x + a[1][2] * v.y + a[2][2] * v.z};
}
}  // namespace

namespace {

// A slope_map's height at value v: the Hermite cubic between the entries around it, in the
// weight t from 0 to 1 between them, its slopes per unit of t (POV-Ray's: not per unit of the
// value, so the same slopes are steeper between entries closer together).
double slope_height(const std::vector<Normal::SlopeEntry>& map, double v) {
  const auto [i, w] = map_place(map, v);
  if (w >= 1 || i == 0) return map[i].height;
  const Normal::SlopeEntry &a = map[i - 1], &b = map[i];
  const double t = w, t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * a.height + (t3 - 2 * t2 + t) * a.slope +
         (-2 * t3 + 3 * t2) * b.height + (t3 - t2) * b.slope;
}

// The slope of a pattern's value around `p`: its values at p + h s over the tetrahedron's
// corners s, each sample point taken to pattern space by `at`, weighted by s. For a linear
// value the sum is 4h/3 times its gradient, so it is scaled by 3 / 4h.
template <class At>
Vec3 pattern_slope(const Normal& normal, At&& at, Vec3 p) {
  const double h = normal.accuracy;
  Vec3 sum;
  for (const Vec3& s : kTetrahedron) {
    const double v = pattern_value(normal.pattern, at(p + s * h));
    sum = sum + s * (normal.slope_map.empty() ? v : slope_height(normal.slope_map, v));
  }
  return sum * (3 / (4 * h));
}

// What a normal pattern adds to the unit normal at `p` (pattern space, through `at`): the
// slope of the value, against which the normal leans by 2/15 of the bump size; quilted has a
// lean of its own in POV-Ray (normal.cpp, not from its value): the offset from its cube's
// centre times the cubic, times the bump size, so the normal bulges out of every cube.
template <class At>
Vec3 pattern_lean(const Normal& normal, At&& at, Vec3 p) {
  if (normal.pattern.pattern == Pigment::Pattern::Quilted) {
    const Pigment& pg = normal.pattern;
    const Quilt q = quilt(turbulent(pg, at(p)), pg.control0, pg.control1);
    return q.offset * (q.cubic * normal.amount);
  }
  return pattern_slope(normal, at, p) * -(normal.amount * kSlopeScale);
}

}  // namespace

namespace {

// A bump_map's height at image coordinates: the file's grey (0.297 red + 0.589 green + 0.114
// blue, without gamma), or with use_index a palette image's index (the weighted indices
// truncated, as POV-Ray interpolates them), times the bump size.
double bump_height(const Normal& normal, double xc, double yc) {
  const Pigment& pg = normal.pattern;
  const ImageSamples s = image_samples(pg, xc, yc);
  double sum = 0;
  if (normal.palette_indices) {
    for (int i = 0; i < s.count; ++i)
      sum +=
          (*normal.palette_indices)[static_cast<std::size_t>(s.y[i]) * pg.image->width + s.x[i]] *
          s.weight[i];
    return normal.amount * static_cast<int>(sum);
  }
  const ColorSpace raw{false, 1};
  for (int i = 0; i < s.count; ++i) {
    const Color c = texel(pg, s.x[i], s.y[i], raw).rgb;
    sum += (0.297 * c.r + 0.589 * c.g + 0.114 * c.b) * s.weight[i];
  }
  return normal.amount * sum;
}

// POV-Ray's bump map (its documented image heights, the lean read from its source): the
// heights at the point and at the pixels one left and one right of it in the row below
// make a triangle, (0, h1, 0), (-1, h2, 1), (1, h3, 1); its normal, taken in a frame whose
// y is the surface normal and whose x is that normal crossed with +y (in pattern space),
// is the new normal.
Vec3 bump_mapped_normal(const Normal& normal, const Transform& space, Vec3 point, Vec3 n) {
  const Pigment& pg = normal.pattern;
  double xc, yc;
  if (!image_place(pg, turbulent(pg, space.inv.point(point)), xc, yc)) return n;
  const int w = pg.image->width, h = pg.image->height;
  auto step = [](double a, double by, int size) {
    a += by;
    return a < 0 ? a + size : a >= size ? a - size : a;
  };
  const double h1 = bump_height(normal, xc, yc);
  const double x2 = step(xc, -1, w), y2 = step(yc, 1, h);
  const double h2 = bump_height(normal, x2, y2);
  const double h3 = bump_height(normal, step(x2, 2, w), y2);
  const Vec3 bump = normalize(cross(Vec3(2, h3 - h2, 0), Vec3(1, h1 - h2, -1)));
  constexpr double kEpsilon = 1e-10;
  Vec3 ny = normalize(transpose_times(space.fwd, n));
  Vec3 nx = cross(ny, Vec3(0, 1, 0));
  double len = length(nx);
  if (len < kEpsilon) {
    ny = Vec3(0, std::abs(ny.y - 1) < kEpsilon ? 1 : -1, 0);
    nx = Vec3(1, 0, 0);
    len = 1;
  }
  nx = nx / len;
  const Vec3 nz = normalize(cross(nx, ny));
  const Vec3 tilted = transpose_times(space.inv, nx * bump.x + ny * bump.y - nz * bump.z);
  const double l = length(tilted);
  return l > 0 && std::isfinite(l) ? tilted / l : n;
}

}  // namespace

Vec3 perturbed_normal(const Normal& normal, const Transform& space, Vec3 point, Vec3 n) {
  if (normal.pattern.pattern == Pigment::Pattern::ImageMap)
    return bump_mapped_normal(normal, space, point, n);
  if (!normal.normal_map.empty()) {
    // POV-Ray blends the two entries' normals by the weights and normalises the sum.
    const double v = pattern_value(normal.pattern, space.inv.point(point));
    const auto [i, w] = map_place(normal.normal_map, v);
    const Normal& hi = normal.normal_map[i].normal;
    const Vec3 b = perturbed_normal(hi, space * hi.pattern.transform, point, n);
    if (w >= 1 || i == 0) return b;
    const Normal& lo = normal.normal_map[i - 1].normal;
    const Vec3 a = perturbed_normal(lo, space * lo.pattern.transform, point, n);
    const Vec3 sum = a * (1 - w) + b * w;
    const double len = length(sum);
    return len > 0 && std::isfinite(len) ? sum / len : n;
  }
  // As POV-Ray does, the normal is tilted in pattern space, so a scaled pattern gives bumps
  // of the same steepness: the normal goes into pattern space, leans against the slope of
  // the pattern's value there (pattern_lean), and comes back.
  const Vec3 q = space.inv.point(point);
  const Vec3 np = normalize(transpose_times(space.fwd, n));
  const Vec3 lean = pattern_lean(
      normal, [](Vec3 x) { return x; }, q);
  const Vec3 tilted = transpose_times(space.inv, np + lean);
  const double len = length(tilted);
  return len > 0 && std::isfinite(len) ? tilted / len : n;
}

Vec3 perturbed_normal_along(const Normal& normal, const std::function<Vec3(Vec3)>& to_pattern,
                            Vec3 point, Vec3 n) {
  if (!normal.normal_map.empty()) {
    const double v = pattern_value(normal.pattern, to_pattern(point));
    const auto [i, w] = map_place(normal.normal_map, v);
    auto entry = [&](const Normal& e) {
      return perturbed_normal_along(
          e, [&](Vec3 p) { return e.pattern.transform.inv.point(to_pattern(p)); }, point, n);
    };
    const Vec3 b = entry(normal.normal_map[i].normal);
    if (w >= 1 || i == 0) return b;
    const Vec3 sum = entry(normal.normal_map[i - 1].normal) * (1 - w) + b * w;
    const double len = length(sum);
    return len > 0 && std::isfinite(len) ? sum / len : n;
  }
  const Vec3 tilted = n + pattern_lean(normal, to_pattern, point);
  const double len = length(tilted);
  return len > 0 && std::isfinite(len) ? tilted / len : n;
}

bool pigment_is_opaque(const Pigment& pg) {
  switch (pg.pattern) {
    case Pigment::Pattern::Solid:
      return pg.filter == 0 && pg.transmit == 0;
    case Pigment::Pattern::Checker:
    case Pigment::Pattern::Brick:
    case Pigment::Pattern::Hexagon:
      return std::all_of(pg.checker.begin(), pg.checker.end(), pigment_is_opaque);
    case Pigment::Pattern::ImageMap:
      return !pg.image->has_alpha && pg.image_filter_all == 0 && pg.image_transmit_all == 0 &&
             !pg.once;
    default:
      if (!pg.pigment_map.empty()) {
        return std::all_of(pg.pigment_map.begin(), pg.pigment_map.end(),
                           [](const PigmentMapEntry& e) { return pigment_is_opaque(e.pigment); });
      }
      return std::all_of(pg.color_map.begin(), pg.color_map.end(), [](const ColorMapEntry& e) {
        return e.colour.filter == 0 && e.colour.transmit == 0;
      });
  }
  return false;
}

const char* own_noise_in(const Function& f) {
  for (const FunctionOp& op : f.code)
    if (op.code == FunctionOp::Code::Internal && op.fn_index == kNoise3dInternal)
      return "f_noise3d";
  for (const auto& callee : f.callees)
    if (const char* n = own_noise_in(*callee)) return n;
  for (const auto& pattern : f.patterns)
    if (const char* n = own_noise_in(*pattern)) return n;
  if (f.pigment) return own_noise_in(*f.pigment);  // a colour function, pigment_pattern
  return nullptr;
}

const char* own_noise_in(const Pigment& pg) {
  using P = Pigment::Pattern;
  if (pg.turbulence.x != 0 || pg.turbulence.y != 0 || pg.turbulence.z != 0) return "turbulence";
  switch (pg.pattern) {
    case P::Bozo:
      return "bozo";
    case P::Granite:
      return "granite";
    case P::Agate:
      return "agate";
    case P::Wrinkles:
      return "wrinkles";
    case P::Dents:
      return "dents";
    case P::Crackle:
      return "crackle";
    case P::Ripples:
      return "ripples";
    case P::Waves:
      return "waves";
    case P::Function:
      if (const char* n = own_noise_in(*pg.function)) return n;
      break;
    default:
      break;
  }
  for (const Pigment& c : pg.checker)
    if (const char* n = own_noise_in(c)) return n;
  for (const PigmentMapEntry& e : pg.pigment_map)
    if (const char* n = own_noise_in(e.pigment)) return n;
  return nullptr;
}

const char* own_noise_in(const Normal& normal) {
  if (const char* n = own_noise_in(normal.pattern)) return n;
  for (const NormalMapEntry& e : normal.normal_map)
    if (const char* n = own_noise_in(e.normal)) return n;
  return nullptr;
}

}  // namespace dispatcher::builtin
