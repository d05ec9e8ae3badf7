#include "adapters/builtin/geometry/spline_curve.h"

#include "adapters/builtin/geometry/polynomial.h"

#include <algorithm>
#include <cmath>

namespace dispatcher::builtin {

namespace {

constexpr double kEndMargin = 1e-9;

double cubic(const std::array<double, 4>& c, double s) {
  return ((c[3] * s + c[2]) * s + c[1]) * s + c[0];
}

// The parameters in (0, 1) where a cubic's derivative is zero, ascending; returns how many.
int turning_points(const std::array<double, 4>& c, double s[2]) {
  const double d[3] = {c[1], 2 * c[2], 3 * c[3]};
  const int n = polynomial_roots_between(d, 2, 0, 1, s);
  int kept = 0;
  for (int i = 0; i < n; ++i)
    if (s[i] > 0 && s[i] < 1) s[kept++] = s[i];
  return kept;
}

}  // namespace

int spline_span(SplineType type) {
  switch (type) {
    case SplineType::Linear:
      return 2;
    case SplineType::Quadratic:
      return 3;
    case SplineType::Cubic:
    case SplineType::Bezier:
      return 4;
  }
  return 2;
}

Point2 CurveSegment::at(double s) const { return {cubic(x, s), cubic(y, s)}; }

Point2 CurveSegment::tangent(double s) const {
  return {(3 * x[3] * s + 2 * x[2]) * s + x[1], (3 * y[3] * s + 2 * y[2]) * s + y[1]};
}

CurveSegment spline_segment(SplineType type, const Point2* p) {
  CurveSegment seg;
  // Power-form coefficients (constant first) of one coordinate from its point values.
  auto fill = [&](std::array<double, 4>& c, double p0, double p1, double p2, double p3) {
    switch (type) {
      case SplineType::Linear:
        c = {p0, p1 - p0, 0, 0};
        break;
      case SplineType::Quadratic:
        c = {p1, 0.5 * (p2 - p0), 0.5 * p0 - p1 + 0.5 * p2, 0};
        break;
      case SplineType::Cubic:
        c = {p1, 0.5 * (p2 - p0), p0 - 2.5 * p1 + 2 * p2 - 0.5 * p3,
             -0.5 * p0 + 1.5 * p1 - 1.5 * p2 + 0.5 * p3};
        break;
      case SplineType::Bezier:
        c = {p0, 3 * (p1 - p0), 3 * p0 - 6 * p1 + 3 * p2, p3 - 3 * p2 + 3 * p1 - p0};
        break;
    }
  };
  const int span = spline_span(type);
  const Point2 q[4] = {p[0], p[1], span > 2 ? p[2] : p[1], span > 3 ? p[3] : p[1]};
  fill(seg.x, q[0].x, q[1].x, q[2].x, q[3].x);
  fill(seg.y, q[0].y, q[1].y, q[2].y, q[3].y);
  seg.degree = type == SplineType::Linear ? 1 : type == SplineType::Quadratic ? 2 : 3;
  switch (type) {
    case SplineType::Linear:
      seg.start = q[0];
      seg.end = q[1];
      break;
    case SplineType::Quadratic:
    case SplineType::Cubic:
      seg.start = q[1];
      seg.end = q[2];
      break;
    case SplineType::Bezier:
      seg.start = q[0];
      seg.end = q[3];
      break;
  }
  seg.lo = {std::min(seg.start.x, seg.end.x), std::min(seg.start.y, seg.end.y)};
  seg.hi = {std::max(seg.start.x, seg.end.x), std::max(seg.start.y, seg.end.y)};
  double s[2];
  for (int i = 0, n = turning_points(seg.x, s); i < n; ++i) {
    seg.lo.x = std::min(seg.lo.x, cubic(seg.x, s[i]));
    seg.hi.x = std::max(seg.hi.x, cubic(seg.x, s[i]));
  }
  for (int i = 0, n = turning_points(seg.y, s); i < n; ++i) {
    seg.lo.y = std::min(seg.lo.y, cubic(seg.y, s[i]));
    seg.hi.y = std::max(seg.hi.y, cubic(seg.y, s[i]));
  }
  return seg;
}

void Curve::add(const CurveSegment& s) {
  segments.push_back(s);
  lo = {std::min(lo.x, s.lo.x), std::min(lo.y, s.lo.y)};
  hi = {std::max(hi.x, s.hi.x), std::max(hi.y, s.hi.y)};
}

bool Curve::inside(double x, double y) const {
  bool in = false;
  for (const CurveSegment& seg : segments) {
    if (y < seg.lo.y || y > seg.hi.y || x >= seg.hi.x) continue;
    // Between its turning points y(s) is monotonic: a crossing of the height y where the
    // sides of the piece's ends differ. The ends of the segment are its exact points, so
    // that two segments meeting at a point agree on which side of y it lies.
    double edges[4];
    int ne = 0;
    edges[ne++] = 0;
    ne += turning_points(seg.y, edges + ne);
    edges[ne++] = 1;
    auto above = [&](int e) {
      const double v = e == 0 ? seg.start.y : e == ne - 1 ? seg.end.y : cubic(seg.y, edges[e]);
      return v > y;
    };
    bool prev = above(0);
    for (int e = 1; e < ne; ++e) {
      const bool cur = above(e);
      if (cur == prev) continue;
      prev = cur;
      double s;
      if (seg.degree == 1) {
        s = (y - seg.start.y) / (seg.end.y - seg.start.y);
      } else {
        auto f = [&](double u) { return cubic(seg.y, u) - y; };
        const double lo = edges[e - 1];
        s = bisect_root(f, lo, edges[e], f(lo), 0);
      }
      const double xs =
          seg.degree == 1 ? seg.start.x + s * (seg.end.x - seg.start.x) : cubic(seg.x, s);
      if (xs > x) in = !in;
    }
  }
  return in;
}

int Curve::segment_line_crossings(const CurveSegment& seg, double a, double b, double c,
                                  double s[3]) {
  // A line that leaves the segment's bounds on one side misses it.
  const double corners[4] = {a * seg.lo.x + b * seg.lo.y + c, a * seg.hi.x + b * seg.lo.y + c,
                             a * seg.lo.x + b * seg.hi.y + c, a * seg.hi.x + b * seg.hi.y + c};
  if (std::all_of(corners, corners + 4, [](double v) { return v > 0; }) ||
      std::all_of(corners, corners + 4, [](double v) { return v < 0; }))
    return 0;
  const double g[4] = {a * seg.x[0] + b * seg.y[0] + c, a * seg.x[1] + b * seg.y[1],
                       a * seg.x[2] + b * seg.y[2], a * seg.x[3] + b * seg.y[3]};
  // A little past the ends, so that a crossing where two segments meet is not lost to
  // rounding by both.
  return polynomial_roots_between(g, seg.degree, -kEndMargin, 1 + kEndMargin, s);
}

Curve::Nearest Curve::nearest(double x, double y) const {
  Nearest best;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const CurveSegment& seg = segments[i];
    // No point of the segment is nearer than its bounds.
    const double bx = std::max({seg.lo.x - x, 0.0, x - seg.hi.x});
    const double by = std::max({seg.lo.y - y, 0.0, y - seg.hi.y});
    if (std::hypot(bx, by) >= best.distance) continue;
    auto consider = [&](double s) {
      const Point2 p = s == 0 ? seg.start : s == 1 ? seg.end : seg.at(s);
      const double d = std::hypot(p.x - x, p.y - y);
      if (d < best.distance) best = {i, s, d};
    };
    consider(0);
    consider(1);
    // Where (p(s) - q) . p'(s) = 0: a polynomial of degree 2 * degree - 1.
    double g[6] = {};
    const std::array<double, 4>* c[2] = {&seg.x, &seg.y};
    const double q[2] = {x, y};
    for (int k = 0; k < 2; ++k) {
      std::array<double, 4> p = *c[k];
      p[0] -= q[k];
      const double dp[3] = {p[1], 2 * p[2], 3 * p[3]};
      for (int m = 0; m < 4; ++m)
        for (int n = 0; n < 3; ++n) g[m + n] += p[m] * dp[n];
    }
    double s[5];
    const int n = polynomial_roots_between(g, 2 * seg.degree - 1, 0, 1, s);
    for (int k = 0; k < n; ++k) consider(s[k]);
  }
  return best;
}

Point2 Curve::outward_normal(const Nearest& at) const {
  const CurveSegment& seg = segments[at.segment];
  auto normal_at = [&](double s) -> Point2 {
    Point2 t = seg.tangent(s);
    double len = std::hypot(t.x, t.y);
    if (!(len > 0)) {  // a cusp: the chord through it
      const Point2 a = seg.at(std::max(s - 1e-4, 0.0)), b = seg.at(std::min(s + 1e-4, 1.0));
      t = {b.x - a.x, b.y - a.y};
      len = std::hypot(t.x, t.y);
      if (!(len > 0)) return {1, 0};
    }
    return {t.y / len, -t.x / len};
  };
  Point2 n = normal_at(at.s);
  // Which side is out is judged a little way from the segment's ends, where a neighbour's
  // side does not interfere.
  const double s = std::clamp(at.s, 1e-3, 1 - 1e-3);
  const Point2 m = normal_at(s), p = seg.at(s);
  const double step = 1e-7 * std::max({hi.x - lo.x, hi.y - lo.y, 1e-300});
  if (inside(p.x + m.x * step, p.y + m.y * step)) n = {-n.x, -n.y};
  return n;
}

}  // namespace dispatcher::builtin
