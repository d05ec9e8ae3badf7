#include "adapters/builtin/geometry/glyph.h"

#include "adapters/builtin/geometry/roots.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dispatcher::builtin {

void GlyphOutline::add(double x0, double y0, double x1, double y1) {
  if (x0 == x1 && y0 == y1) return;
  if (edges.empty()) {
    x_min = x_max = x0;
    y_min = y_max = y0;
  }
  for (double x : {x0, x1}) x_min = std::min(x_min, x), x_max = std::max(x_max, x);
  for (double y : {y0, y1}) y_min = std::min(y_min, y), y_max = std::max(y_max, y);
  edges.push_back({x0, y0, x1, y1});
}

bool GlyphOutline::inside_2d(double x, double y) const {
  bool in = false;
  for (const Edge& e : edges) {
    // Half-open in y, so a vertex shared by two edges counts once.
    if ((e.y0 > y) != (e.y1 > y)) {
      const double xc = e.x0 + (y - e.y0) * (e.x1 - e.x0) / (e.y1 - e.y0);
      if (xc > x) in = !in;
    }
  }
  return in;
}

int glyph_roots(const GlyphOutline& g, double depth, Vec3 o, Vec3 d, double tmin, double tmax,
                double* t, int max) {
  NearestRoots nearest(t, max, tmin, tmax);
  // The two caps.
  if (d.z != 0) {
    for (double z : {0.0, depth}) {
      const double s = (z - o.z) / d.z;
      if (s > tmin && s < tmax && g.inside_2d(o.x + d.x * s, o.y + d.y * s)) nearest.keep(s);
    }
  }
  // The walls: where the ray's x-y shadow crosses an edge, within the depth.
  for (const GlyphOutline::Edge& e : g.edges) {
    const double ex = e.x1 - e.x0, ey = e.y1 - e.y0;
    const double den = d.x * ey - d.y * ex;
    if (den == 0) continue;
    const double wx = e.x0 - o.x, wy = e.y0 - o.y;
    const double s = (wx * ey - wy * ex) / den;    // along the ray
    const double u = (wx * d.y - wy * d.x) / den;  // along the edge
    if (!(u >= 0 && u < 1) || !(s > tmin && s < tmax)) continue;
    const double z = o.z + d.z * s;
    if (z >= 0 && z <= depth) nearest.keep(s);
  }
  return nearest.count();
}

bool glyph_inside(const GlyphOutline& g, double depth, Vec3 q) {
  return q.z > 0 && q.z < depth && g.inside_2d(q.x, q.y);
}

Vec3 glyph_normal(const GlyphOutline& g, double depth, Vec3 q, double* distance) {
  // The nearest of the caps (where q is over the glyph) and the walls.
  double best = std::numeric_limits<double>::infinity();
  Vec3 n(0, 0, -1);
  if (g.inside_2d(q.x, q.y)) {
    if (std::abs(q.z) < best) best = std::abs(q.z), n = {0, 0, -1};
    if (std::abs(q.z - depth) < best) best = std::abs(q.z - depth), n = {0, 0, 1};
  }
  for (const GlyphOutline::Edge& e : g.edges) {
    const double ex = e.x1 - e.x0, ey = e.y1 - e.y0, len2 = ex * ex + ey * ey;
    const double u = std::clamp(((q.x - e.x0) * ex + (q.y - e.y0) * ey) / len2, 0.0, 1.0);
    const double px = e.x0 + ex * u - q.x, py = e.y0 + ey * u - q.y;
    const double dz = q.z < 0 ? -q.z : (q.z > depth ? q.z - depth : 0);
    const double dist = std::sqrt(px * px + py * py + dz * dz);
    if (dist < best) {
      best = dist;
      const double len = std::sqrt(len2);
      n = {ey / len, -ex / len, 0};
    }
  }
  if (n.z == 0) {
    // Outward: a step along it from the wall leaves the glyph.
    const double step = 1e-7 * std::max(g.x_max - g.x_min, g.y_max - g.y_min);
    const Vec3 w = q + n * (best + step);
    if (g.inside_2d(w.x, w.y)) n = -n;
  }
  if (distance) *distance = best;
  return n;
}

}  // namespace dispatcher::builtin
