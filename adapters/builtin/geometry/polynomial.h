// POV-Ray's polynomial surfaces (quadric, cubic, quartic, poly up to order 4): the points
// where a polynomial in x, y and z is 0, inside where it is negative. A ray's roots are those
// of the polynomial along it, a polynomial in t of the same order, each bracketed between the
// critical points of that polynomial (found the same way, one order lower) and bisected, so
// no crossing that changes sign is missed.
#pragma once

#include "adapters/builtin/geometry/vecmath.h"

#include <cstdint>
#include <vector>

namespace dispatcher::builtin {

constexpr int kMaxPolyOrder = 4;  // leaf_roots returns at most 4 crossings

struct PolyTerm {
  double c = 0;
  std::uint8_t i = 0, j = 0, k = 0;  // c x^i y^j z^k
};

struct Polynomial {
  int order = 2;
  std::vector<PolyTerm> terms;  // the non-zero ones
  // From POV-Ray's coefficient list for `order`: x^i y^j z^k for i from the order down, then
  // j, then k, every total degree up to the order ((order+1)(order+2)(order+3)/6 numbers).
  static Polynomial from_pov(int order, const std::vector<double>& coefficients);
  double value(Vec3 p) const;
  Vec3 gradient(Vec3 p) const;
  // Sum of |terms| at p: the scale of the rounding error of value(p).
  double magnitude(Vec3 p) const;
};

// How many coefficients POV-Ray lists for a polynomial of this order.
constexpr int poly_coefficient_count(int order) {
  return (order + 1) * (order + 2) * (order + 3) / 6;
}

// Real roots t of the polynomial along o + t d (any direction length); returns how many
// (<= 4), unsorted.
int polynomial_roots(const Polynomial& p, Vec3 o, Vec3 d, double t[4]);

// The highest degree polynomial_roots_between solves (a lathe of cubic segments needs 6).
constexpr int kMaxRootDegree = 6;

// Real roots in [lo, hi] of a[0] + a[1] x + ... + a[degree] x^degree (degree <=
// kMaxRootDegree), ascending; returns how many (<= degree). Leading terms that stay
// negligible over the interval lower the degree. Each root is bracketed between the critical
// points and bisected, so none that changes sign is missed.
int polynomial_roots_between(const double* a, int degree, double lo, double hi, double* out);

// The root of f in [lo, hi] where f changes sign (f(lo) = flo), bisected until the interval is
// `tolerance` wide (0: until lo and hi are neighbouring doubles).
template <class F>
double bisect_root(const F& f, double lo, double hi, double flo, double tolerance) {
  for (int it = 0; it < 100 && hi - lo > tolerance; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    const double fm = f(mid);
    if ((fm < 0) == (flo < 0)) {
      lo = mid;
      flo = fm;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

}  // namespace dispatcher::builtin
