#include "adapters/builtin/render/patterns.h"

#include <algorithm>
#include <cmath>

#include "adapters/builtin/render/image_map.h"

namespace dispatcher::builtin {

namespace {

constexpr double kSmallTolerance = 1e-4;  // POV-Ray's nudge before the checker's floor()

// POV-Ray's wave step for every pattern value: fmod(v, 1.00001), negatives wrapped into [0, 1).
double wrap_value(double v) {
  v = std::fmod(v, 1.00001);
  if (v < 0) v -= std::floor(v);
  return v;
}

RGBFT mix(const RGBFT& a, const RGBFT& b, double wa, double wb) {
  return {a.rgb * wa + b.rgb * wb, a.filter * wa + b.filter * wb, a.transmit * wa + b.transmit * wb};
}

RGBFT color_map_at(const std::vector<ColorMapEntry>& map, double v) {
  if (map.empty()) return {Color(v), 0, 0};  // POV-Ray's default map: black to white
  if (v <= map.front().value) return map.front().colour;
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

// The pixel at continuous image coordinates, nearest or interpolated (POV-Ray's layout).
RGBFT image_at(const Pigment& pg, double xc, double yc, const ColorSpace& space) {
  const ImageMap& img = *pg.image;
  const int w = img.width, h = img.height;
  auto wrap_index = [](double v, int n) {
    double r = std::fmod(v, static_cast<double>(n));
    if (r < 0) r += n;
    return std::clamp(static_cast<int>(r), 0, n - 1);
  };
  auto pixel = [&](double x, double y) {
    int ix, iy;
    if (pg.once) {
      ix = x < 0 ? 0 : x >= w ? w - 1 : static_cast<int>(x);
      iy = y < 0 ? 0 : y >= h ? h - 1 : static_cast<int>(y);
    } else {
      ix = wrap_index(x, w);
      iy = wrap_index(y, h);
    }
    return texel(pg, ix, iy, space);
  };
  if (pg.interpolate == 0) return pixel(xc, yc);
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
    const double w0 = 1 / ((1 - p) * (1 - p) + (1 - q) * (1 - q)), w1 = 1 / (p * p + (1 - q) * (1 - q));
    const double w2 = 1 / ((1 - p) * (1 - p) + q * q), w3 = 1 / (p * p + q * q);
    const double sum = w0 + w1 + w2 + w3;
    f[0] = w0 / sum;
    f[1] = w1 / sum;
    f[2] = w2 / sum;
    f[3] = w3 / sum;
    for (double& x : f)
      if (!std::isfinite(x)) x = 0;
  }
  const RGBFT c0 = pixel(ix, iy), c1 = pixel(ix - 1, iy), c2 = pixel(ix, iy - 1), c3 = pixel(ix - 1, iy - 1);
  RGBFT out;
  out.rgb = c0.rgb * f[0] + c1.rgb * f[1] + c2.rgb * f[2] + c3.rgb * f[3];
  out.filter = c0.filter * f[0] + c1.filter * f[1] + c2.filter * f[2] + c3.filter * f[3];
  out.transmit = c0.transmit * f[0] + c1.transmit * f[1] + c2.transmit * f[2] + c3.transmit * f[3];
  return out;
}

}  // namespace

RGBFT evaluate_pigment(const Pigment& pg, Vec3 p, const ColorSpace& space) {
  switch (pg.pattern) {
    case Pigment::Pattern::Solid:
      return {pg.rgb, pg.filter, pg.transmit};
    case Pigment::Pattern::Checker: {
      const long long v = static_cast<long long>(std::floor(p.x + kSmallTolerance) +
                                                 std::floor(p.y + kSmallTolerance) +
                                                 std::floor(p.z + kSmallTolerance));
      const Pigment& sub = pg.checker[(v & 1) ? 1 : 0];
      return evaluate_pigment(sub, sub.transform.inv.point(p), space);
    }
    case Pigment::Pattern::Gradient: {
      double v = dot(p, pg.gradient);
      if (v > 1) v = std::fmod(v, 1.0);
      return color_map_at(pg.color_map, wrap_value(v));
    }
    case Pigment::Pattern::ImageMap: {
      const ImageMap& img = *pg.image;
      // Planar map: x across the image, y up it; the unit square holds one copy.
      if (pg.once && (p.x < 0 || p.x > 1 || p.y < 0 || p.y > 1)) return {Color(1), 0, 1};
      double u = std::fmod(p.x * img.width, static_cast<double>(img.width));
      double v = std::fmod(p.y * img.height, static_cast<double>(img.height));
      u += 1e-10;
      v += 1e-10;
      if (pg.once && (u >= img.width || v >= img.height || u < 0 || v < 0)) return {Color(1), 0, 1};
      auto wrap = [](double a, double n) {
        a = std::fmod(a, n);
        return a < 0 ? a + n : a;
      };
      return image_at(pg, wrap(u, img.width), wrap(-v, img.height), space);
    }
  }
  return {};
}

bool pigment_is_opaque(const Pigment& pg) {
  switch (pg.pattern) {
    case Pigment::Pattern::Solid: return pg.filter == 0 && pg.transmit == 0;
    case Pigment::Pattern::Checker:
      return std::all_of(pg.checker.begin(), pg.checker.end(), pigment_is_opaque);
    case Pigment::Pattern::Gradient:
      return std::all_of(pg.color_map.begin(), pg.color_map.end(),
                         [](const ColorMapEntry& e) { return e.colour.filter == 0 && e.colour.transmit == 0; });
    case Pigment::Pattern::ImageMap:
      return !pg.image->has_alpha && pg.image_filter_all == 0 && pg.image_transmit_all == 0 && !pg.once;
  }
  return false;
}

}  // namespace dispatcher::builtin
