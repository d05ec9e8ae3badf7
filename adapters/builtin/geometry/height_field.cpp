#include "adapters/builtin/geometry/height_field.h"

#include "adapters/builtin/geometry/roots.h"
#include "adapters/builtin/geometry/shapes.h"

#include <algorithm>
#include <cmath>

namespace dispatcher::builtin {

namespace {

// POV-Ray's add_single_normal: the unit normal (turned upwards) of the triangle from vertex
// (x0, z0) to (x1, z1) and (x2, z2), added to n; false when a vertex is off the grid.
bool add_triangle_normal(const HeightFieldShape& s, int x0, int z0, int x1, int z1, int x2, int z2,
                         Vec3& n) {
  const int xs = s.nx - 1, zs = s.nz - 1;
  for (int v : {x0, x1, x2})
    if (v < 0 || v > xs) return false;
  for (int v : {z0, z1, z2})
    if (v < 0 || v > zs) return false;
  const Vec3 v0(x0, s.at(x0, z0), z0), v1(x1, s.at(x1, z1), z1), v2(x2, s.at(x2, z2), z2);
  Vec3 c = cross(v2 - v0, v1 - v0);
  const double len = length(c);
  c = len > 1e-10 ? c / len : Vec3(0, 1, 0);
  if (c.y < 0) c = -c;
  n = n + c;
  return true;
}

// The two triangles of cell (x, z), by the watertight test, into keep: the crossings inside
// POV-Ray's bounding box, which are those at or above its bottom (the water level).
void cross_cell(const HeightFieldShape& s, int x, int z, Vec3 o, Vec3 d, NearestRoots& keep,
                double& last) {
  const Vec3 p00(x, s.at(x, z), z), p10(x + 1, s.at(x + 1, z), z);
  const Vec3 p01(x, s.at(x, z + 1), z + 1), p11(x + 1, s.at(x + 1, z + 1), z + 1);
  for (int k = 0; k < 2; ++k) {
    TriangleCrossing c;
    const bool hit =
        k == 0 ? cross_triangle(p00, p10, p01, o, d, c) : cross_triangle(p11, p01, p10, o, d, c);
    if (!hit || !(o.y + d.y * c.t >= s.bottom) || c.t == last) continue;
    last = c.t;
    keep.keep(c.t);
  }
}

}  // namespace

HeightFieldShape HeightFieldShape::build(int nx, int nz, std::vector<double> heights,
                                         double water_level, bool smooth) {
  HeightFieldShape s;
  s.nx = nx;
  s.nz = nz;
  s.heights = std::move(heights);
  s.smooth = smooth;
  const auto [lo, hi] = std::minmax_element(s.heights.begin(), s.heights.end());
  s.bottom = std::max(*lo, 65536.0 * water_level) - 0.001;
  s.top = *hi + 0.001;
  s.cell_lo.resize(static_cast<std::size_t>(nx - 1) * static_cast<std::size_t>(nz - 1));
  s.cell_hi.resize(s.cell_lo.size());
  for (int z = 0; z + 1 < nz; ++z) {
    for (int x = 0; x + 1 < nx; ++x) {
      const double a = s.at(x, z), b = s.at(x + 1, z), c = s.at(x, z + 1), e = s.at(x + 1, z + 1);
      const std::size_t i = static_cast<std::size_t>(z) * (nx - 1) + x;
      s.cell_lo[i] = static_cast<float>(std::min({a, b, c, e}));
      s.cell_hi[i] = static_cast<float>(std::max({a, b, c, e}));
    }
  }
  if (smooth) {
    s.normals.resize(s.heights.size());
    for (int z = 0; z < nz; ++z) {
      for (int x = 0; x < nx; ++x) {
        Vec3 n(0, 0, 0);
        add_triangle_normal(s, x, z, x + 1, z, x, z + 1, n);
        add_triangle_normal(s, x, z, x, z + 1, x - 1, z, n);
        add_triangle_normal(s, x, z, x - 1, z, x, z - 1, n);
        add_triangle_normal(s, x, z, x, z - 1, x + 1, z, n);
        const double len = length(n);
        n = len > 1e-10 ? n / len : Vec3(0, 1, 0);
        // Stored as POV-Ray stores them: short integers.
        s.normals[static_cast<std::size_t>(z) * nx + x] =
            Vec3(std::trunc(32767 * n.x), std::trunc(32767 * n.y), std::trunc(32767 * n.z));
      }
    }
  }
  return s;
}

int height_field_roots(const HeightFieldShape& s, Vec3 o, Vec3 d, double tmin, double tmax,
                       double* t, int max) {
  NearestRoots keep(t, max, tmin, tmax);
  // The bounding box: [0, nx - 1] x [bottom, top] x [0, nz - 1].
  const Vec3 blo(0, s.bottom, 0), bhi(s.nx - 1, s.top, s.nz - 1);
  double ta = -kInfinity, tb = kInfinity;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0) {
      if (!(o[i] >= blo[i] && o[i] <= bhi[i])) return 0;
      continue;
    }
    double a = (blo[i] - o[i]) / d[i], b = (bhi[i] - o[i]) / d[i];
    if (a > b) std::swap(a, b);
    ta = std::max(ta, a);
    tb = std::min(tb, b);
  }
  ta = std::max(ta, tmin);
  tb = std::min(tb, tmax);
  if (!(ta <= tb)) return 0;
  const int cx = s.nx - 1, cz = s.nz - 1;  // cells
  const Vec3 start = o + d * ta;
  int x = std::clamp(static_cast<int>(std::floor(start.x)), 0, cx - 1);
  int z = std::clamp(static_cast<int>(std::floor(start.z)), 0, cz - 1);
  const int sx = d.x > 0 ? 1 : -1, sz = d.z > 0 ? 1 : -1;
  auto next_x = [&] { return d.x == 0 ? kInfinity : ((sx > 0 ? x + 1 : x) - o.x) / d.x; };
  auto next_z = [&] { return d.z == 0 ? kInfinity : ((sz > 0 ? z + 1 : z) - o.z) / d.z; };
  const double margin = 1e-9 * (std::abs(s.top) + 1);
  auto cell_in_reach = [&](int cxi, int czi, double t0, double t1) {
    if (cxi < 0 || cxi >= cx || czi < 0 || czi >= cz) return false;
    const std::size_t i = static_cast<std::size_t>(czi) * cx + cxi;
    const double y0 = o.y + d.y * t0, y1 = o.y + d.y * t1;
    return std::max(y0, y1) >= s.cell_lo[i] - margin && std::min(y0, y1) <= s.cell_hi[i] + margin;
  };
  double last = -kInfinity, t0 = ta;
  for (int steps = 0; steps < 4 * (cx + cz) + 8; ++steps) {
    const double tx = next_x(), tz = next_z();
    const double t1 = std::min({tx, tz, tb});
    if (cell_in_reach(x, z, t0, t1)) cross_cell(s, x, z, o, d, keep, last);
    // Past a corner (or nearly): the two cells beside it as well.
    const double near = 1e-9 * (std::abs(t1) + std::abs(t0) + 1e-300);
    if (std::abs(tx - tz) <= near && t1 < tb) {
      if (cell_in_reach(x + sx, z, t0, t1 + near)) cross_cell(s, x + sx, z, o, d, keep, last);
      if (cell_in_reach(x, z + sz, t0, t1 + near)) cross_cell(s, x, z + sz, o, d, keep, last);
    }
    if (t1 >= tb) break;
    if (keep.count() == max && t[max - 1] < t0) break;  // the nearest are all found
    if (tx < tz) {
      x += sx;
    } else {
      z += sz;
    }
    if (x < 0 || x >= cx || z < 0 || z >= cz) break;
    t0 = t1;
  }
  return keep.count();
}

void height_field_cell(const HeightFieldShape& s, Vec3 q, int& x, int& z, double& fx, double& fz) {
  // POV-Ray truncates towards zero and clamps to the last cell.
  x = std::min(static_cast<int>(q.x), s.nx - 2);
  z = std::min(static_cast<int>(q.z), s.nz - 2);
  x = std::max(x, 0);
  z = std::max(z, 0);
  fx = q.x - x;
  fz = q.z - z;
}

bool height_field_inside(const HeightFieldShape& s, Vec3 q) {
  if (q.x < 0 || q.x >= s.nx - 1 || q.z < 0 || q.z >= s.nz - 1) return false;
  if (q.y >= s.top) return false;
  const double water = s.bottom;
  if (q.y < water) return true;
  int px = static_cast<int>(q.x), pz = static_cast<int>(q.z);
  const double fx = q.x - px, fz = q.z - pz;
  Vec3 origin, n;
  if (fx + fz < 1) {
    const double y1 = std::max(s.at(px, pz), water), y2 = std::max(s.at(px + 1, pz), water),
                 y3 = std::max(s.at(px, pz + 1), water);
    origin = Vec3(px, y1, pz);
    n = Vec3(y1 - y2, 1, y1 - y3);
  } else {
    px = static_cast<int>(std::ceil(q.x));
    pz = static_cast<int>(std::ceil(q.z));
    const double y1 = std::max(s.at(px, pz), water), y2 = std::max(s.at(px - 1, pz), water),
                 y3 = std::max(s.at(px, pz - 1), water);
    origin = Vec3(px, y1, pz);
    n = Vec3(y2 - y1, 1, y3 - y1);
  }
  return dot(q, n) < dot(origin, n);
}

Vec3 height_field_normal(const HeightFieldShape& s, Vec3 q) {
  int x, z;
  double fx, fz;
  height_field_cell(s, q, x, z, fx, fz);
  if (fx + fz <= 1) {
    const double y1 = s.at(x, z), y2 = s.at(x + 1, z), y3 = s.at(x, z + 1);
    return {y1 - y2, 1, y1 - y3};
  }
  const double y1 = s.at(x + 1, z + 1), y2 = s.at(x, z + 1), y3 = s.at(x + 1, z);
  return {y2 - y1, 1, y3 - y1};
}

}  // namespace dispatcher::builtin
