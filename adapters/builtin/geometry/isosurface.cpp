#include "adapters/builtin/geometry/isosurface.h"

#include "adapters/builtin/geometry/roots.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dispatcher::builtin {

namespace {

constexpr double kHuge = std::numeric_limits<double>::infinity();

// The function less the threshold; where it is not a number (sqrt of a negative), outside.
double level(const IsosurfaceShape& s, Vec3 q) {
  const double v = s.value(q);
  return std::isnan(v) ? 1e300 : v;
}

// The parameters where o + t d is inside the container, or false.
bool container_chord(const IsosurfaceShape& s, Vec3 o, Vec3 d, double& t0, double& t1) {
  if (s.sphere) {
    const Vec3 f = o - s.centre;
    const double a = dot(d, d);
    const double tc = -dot(f, d) / a;
    const Vec3 l = f + d * tc;
    const double disc = s.radius * s.radius - dot(l, l);
    if (disc < 0) return false;
    const double h = std::sqrt(disc / a);
    t0 = tc - h;
    t1 = tc + h;
    return true;
  }
  t0 = -kHuge;
  t1 = kHuge;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0) {
      if (o[i] < s.lo[i] || o[i] > s.hi[i]) return false;
      continue;
    }
    double a = (s.lo[i] - o[i]) / d[i], b = (s.hi[i] - o[i]) / d[i];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 < t1;
}

// Searches o + t d on [a, b] for the first place where the level's sign turns from `sign`'s
// (+1: outside) to the other. An interval is dropped where max_gradient keeps the level on
// its side (POV-Ray's test), halved otherwise down to the accuracy; a change of sign is then
// bisected until its ends are neighbouring doubles: `lo` keeps the old sign, `hi` the new.
struct Search {
  const IsosurfaceShape& s;
  Vec3 o, d;
  double slope;  // max_gradient per unit of t
  double sign;
  double step;  // the accuracy in units of t (it is a length in the shape's own space)
  int evaluations = 0;
  double f(double t) {
    ++evaluations;
    return sign * level(s, o + d * t);
  }
  bool bisect(double a, double fa, double b, double& lo, double& hi) {
    (void)fa;
    for (int i = 0; i < 200; ++i) {
      const double m = 0.5 * (a + b);
      if (!(m > a && m < b)) break;
      if (f(m) > 0)
        a = m;
      else
        b = m;
    }
    lo = a;
    hi = b;
    return true;
  }
  bool find(double a, double fa, double b, double fb, double& lo, double& hi, int depth) {
    if ((fa + fb - slope * (b - a)) * 0.5 > 0 && fb > 0) return false;
    if (b - a <= step || depth > 60 || evaluations > 100000) {
      if (fb <= 0) return bisect(a, fa, b, lo, hi);
      return false;
    }
    const double m = 0.5 * (a + b);
    const double fm = f(m);
    if (find(a, fa, m, fm, lo, hi, depth + 1)) return true;
    if (fm <= 0) return bisect(a, fa, m, lo, hi);  // steeper than max_gradient said
    return find(m, fm, b, fb, lo, hi, depth + 1);
  }
};

}  // namespace

int isosurface_roots(const IsosurfaceShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t,
                     int max) {
  double c0, c1;
  if (!container_chord(s, o, d, c0, c1)) return 0;
  const double a0 = std::max(c0, tmin), b0 = std::min(c1, tmax);
  if (!(a0 < b0)) return 0;
  const int most = std::min(max, std::max(1, s.max_trace));
  NearestRoots keep(t, most, tmin, tmax);
  int found = 0;
  const double dlen = length(d);
  Search search{s, o, d, s.max_gradient * dlen, 1, s.accuracy / dlen};
  double a = a0;
  double fa = level(s, o + d * a);
  bool inside = fa <= 0;
  // Entering the container where the function is below the threshold: its surface.
  if (inside && c0 >= tmin && !s.open) {
    keep.keep(c0);
    ++found;
  }
  const double fb_end = level(s, o + d * b0);
  while (found < most) {
    search.sign = inside ? -1 : 1;
    double lo, hi;
    if (!search.find(a, search.sign * fa, b0, search.sign * fb_end, lo, hi, 0)) break;
    // The crossing: the end of the bracket on the far side of the surface.
    const double root = 0.5 * (lo + hi);
    keep.keep(root);
    ++found;
    inside = !inside;
    a = hi;
    fa = level(s, o + d * a);
    if ((fa <= 0) != inside) fa = inside ? -0.0 : 0.0;
    if (!(a < b0)) break;
  }
  // Leaving the container inside the solid: its surface again.
  if (found < most && inside && c1 <= tmax && !s.open) keep.keep(c1);
  return keep.count();
}

bool isosurface_inside(const IsosurfaceShape& s, Vec3 q) {
  if (s.sphere) {
    const Vec3 f = q - s.centre;
    if (!(dot(f, f) <= s.radius * s.radius)) return false;
  } else if (!(q.x >= s.lo.x && q.x <= s.hi.x && q.y >= s.lo.y && q.y <= s.hi.y && q.z >= s.lo.z &&
               q.z <= s.hi.z)) {
    return false;
  }
  return level(s, q) < 0;
}

Vec3 isosurface_normal(const IsosurfaceShape& s, Vec3 q, double* distance) {
  Vec3 lo, hi;
  isosurface_box(s, lo, hi);
  const double scale = 1 + std::max(max_abs(lo), max_abs(hi));
  const double v = level(s, q);
  // On the container (and inside the solid): the container's normal.
  const double tol = 1e-9 * scale;
  if (!s.open && v < 0) {
    if (s.sphere) {
      const Vec3 f = q - s.centre;
      const double r = length(f);
      if (std::abs(r - s.radius) <= tol && r > 0) {
        *distance = std::abs(r - s.radius) + tol;
        return f;
      }
    } else {
      int axis = -1;
      double best = tol, side = 1;
      for (int i = 0; i < 3; ++i) {
        const double dl = std::abs(q[i] - s.lo[i]), dh = std::abs(q[i] - s.hi[i]);
        if (dl <= best) {
          best = dl;
          axis = i;
          side = -1;
        }
        if (dh <= best) {
          best = dh;
          axis = i;
          side = 1;
        }
      }
      if (axis >= 0) {
        Vec3 n;
        n[axis] = side;
        *distance = best + tol;
        return n;
      }
    }
  }
  // The function's gradient, by central differences.
  const double h = 1e-6 * scale;
  Vec3 g;
  for (int i = 0; i < 3; ++i) {
    Vec3 a = q, b = q;
    a[i] -= h;
    b[i] += h;
    g[i] = (level(s, b) - level(s, a)) / (2 * h);
  }
  const double len = length(g);
  *distance = (len > 0 && std::isfinite(len) ? std::abs(v) / len : 0) + tol;
  if (!(len > 0) || !std::isfinite(len)) return {0, 1, 0};
  return g;
}

void isosurface_box(const IsosurfaceShape& s, Vec3& lo, Vec3& hi) {
  if (s.sphere) {
    lo = s.centre - Vec3(s.radius);
    hi = s.centre + Vec3(s.radius);
  } else {
    lo = s.lo;
    hi = s.hi;
  }
}

}  // namespace dispatcher::builtin
