#include "adapters/builtin/geometry/polygon.h"

#include <algorithm>
#include <cmath>

namespace dispatcher::builtin {

bool PolygonShape::from_points(const std::vector<Vec3>& points, PolygonShape& out,
                               Transform& frame) {
  // POV-Ray's frame: u towards the first point that differs from the first, w the normal of
  // the first point that is not on that line, v completing them.
  const double eps = 1e-10;
  const Vec3 o = points[0];
  std::size_t i = 1;
  Vec3 u, v, w;
  for (; i < points.size(); ++i) {
    u = points[i] - o;
    if (dot(u, u) > eps) break;
  }
  if (i == points.size()) return false;
  for (++i; i < points.size(); ++i) {
    v = points[i] - o;
    w = cross(u, v);
    if (dot(v, v) > eps && dot(w, w) > eps) break;
  }
  if (i == points.size()) return false;
  u = normalize(cross(v, w));
  v = normalize(cross(w, u));
  w = normalize(w);
  const Vec3 axes[3] = {u, v, w};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      frame.fwd.m[r][c] = axes[c][r];
      frame.inv.m[c][r] = axes[c][r];
    }
    frame.fwd.m[r][3] = o[r];
  }
  for (int c = 0; c < 3; ++c) frame.inv.m[c][3] = -dot(axes[c], o);
  out.points.clear();
  out.lo = {1e300, 1e300};
  out.hi = {-1e300, -1e300};
  for (const Vec3& p : points) {
    const Vec3 q = p - o;
    if (std::abs(dot(q, w)) > 1e-10) return false;  // not in one plane
    const Point2 uv{dot(q, u), dot(q, v)};
    out.points.push_back(uv);
    out.lo = {std::min(out.lo.x, uv.x), std::min(out.lo.y, uv.y)};
    out.hi = {std::max(out.hi.x, uv.x), std::max(out.hi.y, uv.y)};
  }
  return true;
}

bool PolygonShape::contains(double tx, double ty) const {
  const std::size_t n = points.size();
  if (n < 2) return false;
  const Point2* v0 = &points[0];
  const Point2* v1 = &points[1];
  const Point2* first = v0;
  bool y0 = v0->y >= ty, in = false;
  for (std::size_t i = 1; i < n;) {
    const bool y1 = v1->y >= ty;
    if (y0 != y1 && (((v1->y - ty) * (v0->x - v1->x) >= (v1->x - tx) * (v0->y - v1->y)) == y1))
      in = !in;
    // The next outline starts after one that came back to its first point.
    if (i + 2 < n && v1->x == first->x && v1->y == first->y) {
      v0 = &points[++i];
      v1 = &points[++i];
      y0 = v0->y >= ty;
      first = v0;
    } else {
      v0 = v1;
      if (++i >= n) break;
      v1 = &points[i];
      y0 = y1;
    }
  }
  return in;
}

int polygon_roots(const PolygonShape& s, Vec3 o, Vec3 d, double* t) {
  const double len = length(d);
  if (!(std::abs(d.z) >= 1e-10 * len)) return 0;  // along the plane
  const double x = -o.z / d.z;
  const Vec3 p = o + d * x;
  if (p.x < s.lo.x || p.x > s.hi.x || p.y < s.lo.y || p.y > s.hi.y) return 0;
  if (!s.contains(p.x, p.y)) return 0;
  t[0] = x;
  return 1;
}

}  // namespace dispatcher::builtin
