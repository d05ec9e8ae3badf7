#include "adapters/builtin/geometry/torus.h"

#include "adapters/builtin/geometry/polynomial.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace dispatcher::builtin {

namespace {

// Real roots of a x^3 + b x^2 + c x + d (a != 0), unsorted; returns how many.
int cubic_roots(double a, double b, double c, double d, double x[3]) {
  b /= a;
  c /= a;
  d /= a;
  const double q = (3 * c - b * b) / 9, r = (9 * b * c - 27 * d - 2 * b * b * b) / 54;
  const double disc = q * q * q + r * r, shift = b / 3;
  if (disc > 0) {
    const double s = std::cbrt(r + std::sqrt(disc)), u = std::cbrt(r - std::sqrt(disc));
    x[0] = s + u - shift;
    return 1;
  }
  if (q == 0) {
    x[0] = -shift;
    return 1;
  }
  const double theta = std::acos(std::clamp(r / std::sqrt(-q * q * q), -1.0, 1.0));
  const double m = 2 * std::sqrt(-q);
  for (int k = 0; k < 3; ++k) x[k] = m * std::cos((theta + 2 * std::numbers::pi * k) / 3) - shift;
  return 3;
}

// Newton steps on the signed distance to the torus along the ray. The expanded quartic is
// only good to about 1e-14 of the torus' size near a root, more than the error bound a
// spawned ray steps off by; the distance is good to a few eps. The steps are a polish, never
// a search: one longer than the quartic's own uncertainty is not taken.
double polish_root(double R, double r, Vec3 o, Vec3 d, double t) {
  const double longest = 1e-10 * (R + r) / length(d);
  for (int i = 0; i < 2; ++i) {
    const Vec3 p = o + d * t;
    const double q = std::sqrt(p.x * p.x + p.z * p.z), rho = q - R;
    const double dist = std::sqrt(rho * rho + p.y * p.y);
    if (q == 0 || dist == 0) break;
    // Gradient of the distance (unit length) dotted with the direction.
    const double slope = (rho / q * (p.x * d.x + p.z * d.z) + p.y * d.y) / dist;
    if (!(std::abs(slope) > 1e-9 * length(d))) break;  // tangent: no better root to polish to
    const double step = (dist - r) / slope;
    if (!(std::abs(step) < longest)) break;
    t -= step;
  }
  return t;
}

}  // namespace

int torus_roots(double R, double r, Vec3 o, Vec3 d, double t[4]) {
  // Only the chord through the bounding sphere can hold roots; start from its entry so the
  // polynomial's coefficients stay small.
  const double bound = R + r;
  const double dd = dot(d, d);
  const double tc = -dot(o, d) / dd;
  const Vec3 closest = o + d * tc;
  const double disc = bound * bound - dot(closest, closest);
  if (disc <= 0) return 0;
  const double half = std::sqrt(disc / dd);
  const double t_in = tc - half, span = 2 * half;
  const Vec3 p = o + d * t_in;
  const double a2 = dd, a1 = 2 * dot(p, d), a0 = dot(p, p) + R * R - r * r;
  const double R4 = 4 * R * R;
  const double c4 = a2 * a2, c3 = 2 * a2 * a1;
  const double c2 = a1 * a1 + 2 * a2 * a0 - R4 * (d.x * d.x + d.z * d.z);
  const double c1 = 2 * a1 * a0 - 2 * R4 * (p.x * d.x + p.z * d.z);
  const double c0 = a0 * a0 - R4 * (p.x * p.x + p.z * p.z);
  auto f = [&](double x) { return (((c4 * x + c3) * x + c2) * x + c1) * x + c0; };
  // Monotonic pieces between the critical points.
  double edges[5];
  int ne = 0;
  edges[ne++] = 0;
  double crit[3];
  const int nc = cubic_roots(4 * c4, 3 * c3, 2 * c2, c1, crit);
  std::sort(crit, crit + nc);
  for (int i = 0; i < nc; ++i)
    if (crit[i] > 0 && crit[i] < span) edges[ne++] = crit[i];
  edges[ne++] = span;
  int n = 0;
  for (int i = 0; i + 1 < ne && n < 4; ++i) {
    const double lo = edges[i], hi = edges[i + 1];
    const double flo = f(lo), fhi = f(hi);
    if (flo == 0) {
      t[n++] = t_in + lo;
      continue;
    }
    if ((flo < 0) == (fhi < 0)) continue;
    // The tolerance is relative: d is not unit length.
    t[n++] = polish_root(R, r, o, d, t_in + bisect_root(f, lo, hi, flo, 1e-15 * span));
  }
  return n;
}

Vec3 torus_normal(double R, double r, Vec3 p) {
  const double s = dot(p, p) + R * R - r * r;
  return Vec3(4 * s * p.x - 8 * R * R * p.x, 4 * s * p.y, 4 * s * p.z - 8 * R * R * p.z);
}

}  // namespace dispatcher::builtin
