#include "adapters/builtin/geometry/shapes.h"

#include "adapters/builtin/geometry/csg.h"
#include "adapters/builtin/geometry/torus.h"

#include <algorithm>

namespace dispatcher::builtin {

namespace {

// Outward normal of an axis-aligned box at a point on it: the face the point is nearest to,
// measured relative to the box's half size so that flat boxes work too.
Vec3 box_normal(Vec3 lo, Vec3 hi, Vec3 p) {
  const Vec3 c = (lo + hi) * 0.5, h = (hi - lo) * 0.5;
  int axis = 0;
  double best = -1;
  for (int i = 0; i < 3; ++i) {
    const double s = h[i] > 0 ? std::abs(p[i] - c[i]) / h[i] : kInfinity;
    if (s > best) {
      best = s;
      axis = i;
    }
  }
  Vec3 n;
  n[axis] = p[axis] >= c[axis] ? 1 : -1;
  return n;
}

Bounds transformed_bounds(const Transform* t, Vec3 lo, Vec3 hi) {
  Bounds b;
  for (int i = 0; i < 8; ++i) {
    const Vec3 p{i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z};
    b.extend(t ? t->point(p) : p);
  }
  return b;
}

Bounds infinite_bounds() {
  Bounds b;
  b.extend(Vec3(-kInfinity));
  b.extend(Vec3(kInfinity));
  return b;
}

// The ray in a shape's own space; t keeps its meaning (the direction is not renormalised).
Ray local_ray(const Primitive& p, const Geometry& g, const Ray& r) {
  if (p.transform < 0) return r;
  const Matrix34& inv = g.transforms[p.transform].inv;
  return {inv.point(r.o), inv.vector(r.d)};
}

Vec3 local_point(const Primitive& p, const Geometry& g, Vec3 q) {
  return p.transform < 0 ? q : g.transforms[p.transform].inv.point(q);
}

Vec3 world_normal(const Primitive& p, const Geometry& g, Vec3 n) {
  return p.transform < 0 ? n : g.transforms[p.transform].normal(n);
}

// Both roots of a*t^2 + b*t + c (the stable form); returns how many.
int quadratic(double a, double b, double c, double& t0, double& t1) {
  if (a == 0) {
    if (b == 0) return 0;
    t0 = t1 = -c / b;
    return 1;
  }
  const double disc = b * b - 4 * a * c;
  if (disc < 0) return 0;
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  t0 = q / a;
  t1 = q != 0 ? c / q : t0;
  return 2;
}

// Cylinder (r1 == r2) and cone from base a (radius r1) to cap b (radius r2).
int cone_roots(Vec3 base, Vec3 cap, double r1, double r2, bool open, Vec3 o, Vec3 d, double t[4]) {
  const Vec3 axis = cap - base;
  const double h = length(axis);
  const Vec3 w = axis / h;
  const Vec3 oc = o - base;
  const double k = (r2 - r1) / h;  // radius change per unit along the axis
  const double dw = dot(d, w), ow = dot(oc, w), kk = 1 + k * k;
  const double A = dot(d, d) - dw * dw * kk;
  const double B = 2 * (dot(oc, d) - ow * dw * kk - r1 * k * dw);
  const double C = dot(oc, oc) - ow * ow * kk - 2 * r1 * k * ow - r1 * r1;
  int n = 0;
  double q0, q1;
  const int m = quadratic(A, B, C, q0, q1);
  for (int i = 0; i < m; ++i) {
    const double root = i == 0 ? q0 : q1;
    const double s = ow + root * dw;
    if (s >= 0 && s <= h) t[n++] = root;
  }
  if (!open && dw != 0) {
    const double caps[2] = {0, h};
    const double radii[2] = {r1, r2};
    for (int i = 0; i < 2; ++i) {
      if (radii[i] <= 0) continue;
      const double root = (caps[i] - ow) / dw;
      const Vec3 q = oc + d * root - w * caps[i];
      if (dot(q, q) - dot(q, w) * dot(q, w) <= radii[i] * radii[i]) t[n++] = root;
    }
  }
  return n;
}

Vec3 cone_normal(Vec3 base, Vec3 cap, double r1, double r2, bool open, Vec3 p) {
  const Vec3 axis = cap - base;
  const double h = length(axis);
  const Vec3 w = axis / h;
  const Vec3 q = p - base;
  const double s = dot(q, w);
  const Vec3 radial = q - w * s;
  const double rr = length(radial);
  const double k = (r2 - r1) / h;
  if (!open) {
    // On an end cap when the point is on its plane and inside its rim.
    const double tol = 1e-9 * (h + std::max(r1, r2));
    if (std::abs(s) < tol && rr < r1 - tol) return -w;
    if (std::abs(s - h) < tol && rr < r2 - tol) return w;
  }
  if (rr == 0) return s < h / 2 ? -w : w;
  return normalize(radial / rr - w * k);  // gradient of |radial| - r(s)
}

// The outward normal (not normalised) of a prism, lathe, sor or superellipsoid at q, and a
// bound on q's distance to its surface.
Vec3 swept_normal(const Primitive& p, const Geometry& g, Vec3 q, double& distance) {
  switch (p.type) {
    case ShapeType::Prism:
      return prism_normal(*g.prisms[p.extra], q, &distance);
    case ShapeType::Lathe:
      return lathe_normal(*g.lathes[p.extra], q, &distance);
    case ShapeType::Sor:
      return sor_normal(*g.sors[p.extra], q, &distance);
    case ShapeType::Isosurface:
      return isosurface_normal(*g.isosurfaces[p.extra], q, &distance);
    case ShapeType::JuliaFractal:
      return julia_fractal_normal(*g.julia_fractals[p.extra], q, &distance);
    default:
      return superellipsoid_normal(p.radius, p.radius2, q, &distance);
  }
}

// The bounds of a prism, lathe, sor or superellipsoid in its own space.
void swept_box(const Primitive& p, const Geometry& g, Vec3& lo, Vec3& hi) {
  switch (p.type) {
    case ShapeType::Prism:
      prism_box(*g.prisms[p.extra], lo, hi);
      break;
    case ShapeType::Lathe:
      lathe_box(*g.lathes[p.extra], lo, hi);
      break;
    case ShapeType::Sor:
      sor_box(*g.sors[p.extra], lo, hi);
      break;
    case ShapeType::Isosurface:
      isosurface_box(*g.isosurfaces[p.extra], lo, hi);
      break;
    case ShapeType::JuliaFractal:
      julia_fractal_box(*g.julia_fractals[p.extra], lo, hi);
      break;
    default:
      lo = Vec3(-1);
      hi = Vec3(1);
      break;
  }
}

// Outward normal (not normalised, not flipped for inverse) of a shape that is intersected in
// its own space, at a point q of that space.
Vec3 local_normal(const Primitive& p, const Geometry& g, Vec3 q) {
  switch (p.type) {
    case ShapeType::TransformedSphere:
      return q - p.a;
    case ShapeType::TransformedBox:
      return box_normal(p.a, p.b, q);
    case ShapeType::Cylinder:
      return cone_normal(p.a, p.b, p.radius, p.radius, p.flags & kOpen, q);
    case ShapeType::Cone:
      return cone_normal(p.a, p.b, p.radius, p.radius2, p.flags & kOpen, q);
    case ShapeType::Disc:
      return p.b;
    case ShapeType::Torus:
      return torus_normal(p.radius, p.radius2, q);
    case ShapeType::Poly:
      return g.polys[p.extra]->gradient(q);
    case ShapeType::Glyph:
      return glyph_normal(*g.glyphs[p.extra], p.radius, q);
    case ShapeType::Prism:
    case ShapeType::Lathe:
    case ShapeType::Sor:
    case ShapeType::Superellipsoid:
    case ShapeType::Isosurface:
    case ShapeType::JuliaFractal: {
      double distance;
      return swept_normal(p, g, q, distance);
    }
    case ShapeType::Blob: {
      double distance;
      return blob_normal(*g.blobs[p.extra], q, &distance);
    }
    case ShapeType::HeightField:
      return height_field_normal(*g.height_fields[p.extra], q);
    case ShapeType::Polygon:
      return {0, 0, 1};
    default:
      return {0, 0, 1};
  }
}

}  // namespace

int leaf_roots(const Primitive& p, const Geometry& g, const Ray& r, double tmin, double tmax,
               double t[kMaxLeafRoots]) {
  const Ray l = local_ray(p, g, r);
  switch (p.type) {
    case ShapeType::Sphere:
    case ShapeType::TransformedSphere: {
      const Vec3 f = l.o - p.a;
      const double a = dot(l.d, l.d);
      const double tc = -dot(f, l.d) / a;
      const Vec3 q = f + l.d * tc;
      const double disc = p.radius * p.radius - dot(q, q);
      if (disc < 0) return 0;
      const double h = std::sqrt(disc / a);
      t[0] = tc - h;
      t[1] = tc + h;
      return 2;
    }
    case ShapeType::Box:
    case ShapeType::TransformedBox: {
      double t0 = -kInfinity, t1 = kInfinity;
      for (int i = 0; i < 3; ++i) {
        const double inv = 1 / l.d[i];
        double tn = (p.a[i] - l.o[i]) * inv, tf = (p.b[i] - l.o[i]) * inv;
        if (tn > tf) std::swap(tn, tf);
        if (tn > t0) t0 = tn;
        if (tf < t1) t1 = tf;
        if (!(t0 <= t1)) return 0;
      }
      t[0] = t0;
      t[1] = t1;
      return 2;
    }
    case ShapeType::Triangle:
    case ShapeType::SmoothTriangle: {
      const double x = intersect_triangle(p.a, p.b, p.c, l.o, l.d, -kInfinity, kInfinity);
      if (x == kInfinity) return 0;
      t[0] = x;
      return 1;
    }
    case ShapeType::Plane: {
      const double denom = dot(p.a, l.d);
      if (denom == 0) return 0;
      t[0] = (p.radius - dot(p.a, l.o)) / denom;
      return 1;
    }
    case ShapeType::Cylinder:
      return cone_roots(p.a, p.b, p.radius, p.radius, p.flags & kOpen, l.o, l.d, t);
    case ShapeType::Cone:
      return cone_roots(p.a, p.b, p.radius, p.radius2, p.flags & kOpen, l.o, l.d, t);
    case ShapeType::Disc: {
      const double denom = dot(p.b, l.d);
      if (denom == 0) return 0;
      const double x = dot(p.a - l.o, p.b) / denom;
      const Vec3 q = l.o + l.d * x - p.a;
      const double rr = dot(q, q);
      if (rr > p.radius * p.radius || rr < p.radius2 * p.radius2) return 0;
      t[0] = x;
      return 1;
    }
    case ShapeType::Torus:
      return torus_roots(p.radius, p.radius2, l.o, l.d, t);
    case ShapeType::Poly:
      return polynomial_roots(*g.polys[p.extra], l.o, l.d, t);
    case ShapeType::Glyph:
      return glyph_roots(*g.glyphs[p.extra], p.radius, l.o, l.d, tmin, tmax, t, kMaxLeafRoots);
    case ShapeType::Prism:
      return prism_roots(*g.prisms[p.extra], l.o, l.d, tmin, tmax, t, kMaxLeafRoots);
    case ShapeType::Lathe:
      return lathe_roots(*g.lathes[p.extra], l.o, l.d, tmin, tmax, t, kMaxLeafRoots);
    case ShapeType::Sor:
      return sor_roots(*g.sors[p.extra], l.o, l.d, tmin, tmax, t, kMaxLeafRoots);
    case ShapeType::Superellipsoid:
      return superellipsoid_roots(p.radius, p.radius2, l.o, l.d, tmin, tmax, t, kMaxLeafRoots);
    case ShapeType::Blob: {
      // POV-Ray's blobs have no crossings within 0.01 of the ray's origin.
      const double near = 1e-2 / length(r.d);
      return blob_roots(*g.blobs[p.extra], l.o, l.d, std::max(tmin, near), tmax, t, kMaxLeafRoots);
    }
    case ShapeType::HeightField:
      return height_field_roots(*g.height_fields[p.extra], l.o, l.d, tmin, tmax, t, kMaxLeafRoots);
    case ShapeType::Polygon:
      return polygon_roots(*g.polygons[p.extra], l.o, l.d, t);
    case ShapeType::Isosurface:
      return isosurface_roots(*g.isosurfaces[p.extra], l.o, l.d, tmin, tmax, t, kMaxLeafRoots);
    case ShapeType::JuliaFractal:
      return julia_fractal_roots(*g.julia_fractals[p.extra], l.o, l.d, tmin, tmax, t,
                                 kMaxLeafRoots);
    case ShapeType::Csg:
      return 0;
  }
  return 0;
}

bool inside(const Primitive& p, const Geometry& g, Vec3 point) {
  if (p.type == ShapeType::Csg) return csg_inside(g.csg[p.extra], g, point);
  const Vec3 q = local_point(p, g, point);
  bool in = false;
  switch (p.type) {
    case ShapeType::Sphere:
    case ShapeType::TransformedSphere: {
      const Vec3 f = q - p.a;
      in = dot(f, f) < p.radius * p.radius;
      break;
    }
    case ShapeType::Box:
    case ShapeType::TransformedBox:
      in = q.x > p.a.x && q.x < p.b.x && q.y > p.a.y && q.y < p.b.y && q.z > p.a.z && q.z < p.b.z;
      break;
    case ShapeType::Plane:
      in = dot(p.a, q) < p.radius;
      break;
    case ShapeType::Cylinder:
    case ShapeType::Cone: {
      const Vec3 axis = p.b - p.a;
      const double h = length(axis);
      const Vec3 w = axis / h;
      const Vec3 f = q - p.a;
      const double s = dot(f, w);
      const double r2 = p.type == ShapeType::Cylinder ? p.radius : p.radius2;
      const double r = p.radius + (r2 - p.radius) * s / h;
      in = s > 0 && s < h && dot(f, f) - s * s < r * r;
      break;
    }
    case ShapeType::Torus: {
      const double rho = std::sqrt(q.x * q.x + q.z * q.z) - p.radius;
      in = rho * rho + q.y * q.y < p.radius2 * p.radius2;
      break;
    }
    case ShapeType::Poly:
      in = g.polys[p.extra]->value(q) < 0;
      break;
    case ShapeType::Glyph:
      in = glyph_inside(*g.glyphs[p.extra], p.radius, q);
      break;
    case ShapeType::Prism:
      in = prism_inside(*g.prisms[p.extra], q);
      break;
    case ShapeType::Lathe:
      in = lathe_inside(*g.lathes[p.extra], q);
      break;
    case ShapeType::Sor:
      in = sor_inside(*g.sors[p.extra], q);
      break;
    case ShapeType::Superellipsoid:
      in = superellipsoid_value(p.radius, p.radius2, q) < 0;
      break;
    case ShapeType::Blob:
      in = blob_inside(*g.blobs[p.extra], q);
      break;
    case ShapeType::HeightField:
      in = height_field_inside(*g.height_fields[p.extra], q);
      break;
    case ShapeType::Isosurface:
      in = isosurface_inside(*g.isosurfaces[p.extra], q);
      break;
    case ShapeType::JuliaFractal:
      in = julia_fractal_inside(*g.julia_fractals[p.extra], q);
      break;
    case ShapeType::Triangle:
    case ShapeType::SmoothTriangle:
    case ShapeType::Disc:
    case ShapeType::Polygon:
    case ShapeType::Csg:
      in = false;  // surfaces without an inside, as in POV-Ray
      break;
  }
  return in != p.inverse();
}

double intersect(const Primitive& p, const Geometry& g, const Ray& r, double tmin, double tmax,
                 const Primitive** leaf) {
  if (leaf) *leaf = &p;
  switch (p.type) {
    case ShapeType::Sphere:
      return intersect_sphere(p.a, p.radius, r.o, r.d, tmin, tmax);
    case ShapeType::Box:
      return intersect_box(p.a, p.b, r.o, r.d, tmin, tmax);
    case ShapeType::Triangle:
    case ShapeType::SmoothTriangle:
      return intersect_triangle(p.a, p.b, p.c, r.o, r.d, tmin, tmax);
    case ShapeType::Plane:
      return intersect_plane(p.a, p.radius, r.o, r.d, tmin, tmax);
    case ShapeType::TransformedSphere:
    case ShapeType::TransformedBox: {
      const Ray l = local_ray(p, g, r);
      return p.type == ShapeType::TransformedSphere
                 ? intersect_sphere(p.a, p.radius, l.o, l.d, tmin, tmax)
                 : intersect_box(p.a, p.b, l.o, l.d, tmin, tmax);
    }
    case ShapeType::Csg:
      return csg_intersect(g.csg[p.extra], g, r, tmin, tmax, leaf);
    case ShapeType::HeightField: {
      // The nearest crossing only: the traversal stops at the cell that holds it.
      const Ray l = local_ray(p, g, r);
      double t;
      return height_field_roots(*g.height_fields[p.extra], l.o, l.d, tmin, tmax, &t, 1) ? t
                                                                                        : kInfinity;
    }
    default: {
      double t[kMaxLeafRoots];
      const int n = leaf_roots(p, g, r, tmin, tmax, t);
      double best = kInfinity;
      for (int i = 0; i < n; ++i)
        if (t[i] > tmin && t[i] < tmax && t[i] < best) best = t[i];
      return best;
    }
  }
}

namespace {

// A point on a sphere (centre c, radius r) near q: q projected onto the surface along the
// radius. Its error: gamma(5) of the radius vector (its length, one division and one product
// per component), plus the rounding of adding the centre (pbrt-v4 re-projects the same way).
SurfacePoint sphere_point(Vec3 c, double radius, Vec3 q) {
  Vec3 v = q - c;
  const double len = length(v);
  if (len == 0) return {q, Vec3(radius)};
  v = v * (radius / len);
  const Vec3 p = c + v;
  return {p, vabs(v) * rounding_gamma(5) + vabs(p) * rounding_gamma(1)};
}

// A point on a box's face: q with the coordinate of the face the ray crossed set to the
// face's plane, so it has no error across the face. The face is the slab whose parameter is
// t, recomputed with intersect_box's own arithmetic (so the comparison is exact); the other
// coordinates are o + d t with t good to gamma(3).
SurfacePoint box_point(Vec3 lo, Vec3 hi, const Ray& r, double t) {
  const Vec3 q = r.o + r.d * t;
  Vec3 error = (vabs(r.o) + vabs(r.d * t)) * rounding_gamma(5);
  Vec3 p = q;
  int face = -1;
  for (int i = 0; i < 3 && face < 0; ++i) {
    if (slab_t(lo[i], r.o[i], r.d[i]) == t) {
      p[i] = lo[i];
      face = i;
    } else if (slab_t(hi[i], r.o[i], r.d[i]) == t) {
      p[i] = hi[i];
      face = i;
    }
  }
  if (face >= 0) error[face] = 0;
  return {p, error};
}

// Distance bound from q to the surface of a leaf in its own space: the residual of the
// shape's implicit function divided by its gradient's length (first order), plus a bound on
// the rounding of evaluating it. Planes, discs, cylinders, cones and tori use it; it holds
// whatever the root solver's accuracy, since it measures the point itself.
double implicit_distance(const Primitive& p, const Geometry& geometry, Vec3 q) {
  constexpr double g = rounding_gamma(8);
  switch (p.type) {
    case ShapeType::Plane:
      return std::abs(dot(p.a, q) - p.radius) + g * (max_abs(q) + std::abs(p.radius));
    case ShapeType::Disc:
      return std::abs(dot(p.b, q - p.a)) + g * (max_abs(q) + max_abs(p.a));
    case ShapeType::Torus: {
      const double rho = std::sqrt(q.x * q.x + q.z * q.z) - p.radius;
      return std::abs(std::sqrt(rho * rho + q.y * q.y) - p.radius2) +
             g * (max_abs(q) + p.radius + p.radius2);
    }
    case ShapeType::Cylinder:
    case ShapeType::Cone: {
      const double r2 = p.type == ShapeType::Cylinder ? p.radius : p.radius2;
      const Vec3 axis = p.b - p.a;
      const double h = length(axis);
      const Vec3 w = axis / h;
      const Vec3 f = q - p.a;
      const double s = dot(f, w);
      const double rr = length(f - w * s);
      const double k = (r2 - p.radius) / h;
      // The nearest of the side and (unless open) the two cap planes.
      double d = std::abs(rr - (p.radius + k * s)) / std::sqrt(1 + k * k);
      if (!(p.flags & kOpen)) d = std::min({d, std::abs(s), std::abs(s - h)});
      return d + g * (max_abs(q) + max_abs(p.a) + h + std::max(p.radius, r2));
    }
    case ShapeType::Poly: {
      // |f| / |grad f|, with f's own rounding (a few per term) added to |f|.
      const Polynomial& f = *geometry.polys[p.extra];
      const double slope = length(f.gradient(q));
      const double residual =
          std::abs(f.value(q)) + rounding_gamma(3 * kMaxPolyOrder + 8) * f.magnitude(q);
      return slope > 0 ? residual / slope : rounding_gamma(8) * (max_abs(q) + 1);
    }
    case ShapeType::Glyph: {
      const GlyphOutline& o = *geometry.glyphs[p.extra];
      double d = 0;
      glyph_normal(o, p.radius, q, &d);
      return d + g * (max_abs(q) + std::max({std::abs(o.x_min), std::abs(o.x_max),
                                             std::abs(o.y_min), std::abs(o.y_max), p.radius}));
    }
    case ShapeType::Prism:
    case ShapeType::Lathe:
    case ShapeType::Sor:
    case ShapeType::Superellipsoid:
    case ShapeType::Isosurface:
    case ShapeType::JuliaFractal: {
      // The distance to the nearest part of the surface, with the rounding of finding it (a
      // few dozen operations on numbers of the shape's size).
      double d = 0;
      swept_normal(p, geometry, q, d);
      Vec3 lo, hi;
      swept_box(p, geometry, lo, hi);
      return d + rounding_gamma(64) * (max_abs(q) + std::max(max_abs(lo), max_abs(hi)));
    }
    case ShapeType::Blob: {
      // |field - threshold| / |gradient|, with the rounding of a few dozen operations per
      // element on numbers of the blob's size.
      const BlobShape& b = *geometry.blobs[p.extra];
      double d = 0;
      blob_normal(b, q, &d);
      if (!std::isfinite(d)) d = 0;
      return d + rounding_gamma(64) * (max_abs(q) + std::max(max_abs(b.lo), max_abs(b.hi)));
    }
    case ShapeType::Polygon:
      return std::abs(q.z) + g * max_abs(q);
    case ShapeType::HeightField: {
      // The distance from the plane of the triangle under q.
      const HeightFieldShape& h = *geometry.height_fields[p.extra];
      int x, z;
      double fx, fz;
      height_field_cell(h, q, x, z, fx, fz);
      const Vec3 corner =
          fx + fz <= 1 ? Vec3(x, h.at(x, z), z) : Vec3(x + 1, h.at(x + 1, z + 1), z + 1);
      const Vec3 n = height_field_normal(h, q);
      return std::abs(dot(n, q - corner)) / length(n) +
             rounding_gamma(16) * (max_abs(q) + h.top + h.nx + h.nz);
    }
    default:
      return 0;
  }
}

}  // namespace

SurfacePoint surface_point(const Primitive& p, const Geometry& g, const Ray& r, double t) {
  const Transform* xf = p.transform >= 0 ? &g.transforms[p.transform] : nullptr;
  auto to_world = [&](SurfacePoint local) -> SurfacePoint {
    if (!xf) return local;
    return {xf->fwd.point(local.point), xf->fwd.point_error(local.point, local.error)};
  };
  switch (p.type) {
    case ShapeType::Sphere:
      return sphere_point(p.a, p.radius, r.o + r.d * t);
    case ShapeType::Box:
      return box_point(p.a, p.b, r, t);
    case ShapeType::Triangle:
    case ShapeType::SmoothTriangle: {
      TriangleCrossing x;
      if (cross_triangle(p.a, p.b, p.c, r.o, r.d, x)) return triangle_point(p, x);
      break;
    }
    case ShapeType::TransformedSphere: {
      const Ray l = local_ray(p, g, r);
      return to_world(sphere_point(p.a, p.radius, l.o + l.d * t));
    }
    case ShapeType::TransformedBox:
      return to_world(box_point(p.a, p.b, local_ray(p, g, r), t));
    case ShapeType::Plane: {
      // Projected onto the plane along its normal.
      Vec3 q = r.o + r.d * t;
      q = q - p.a * (dot(p.a, q) - p.radius);
      return {q, vabs(p.a) * implicit_distance(p, g, q)};
    }
    case ShapeType::Disc:
    case ShapeType::Cylinder:
    case ShapeType::Cone:
    case ShapeType::Torus:
    case ShapeType::Poly:
    case ShapeType::Glyph:
    case ShapeType::Prism:
    case ShapeType::Lathe:
    case ShapeType::Sor:
    case ShapeType::Superellipsoid:
    case ShapeType::Blob:
    case ShapeType::HeightField:
    case ShapeType::Polygon:
    case ShapeType::Isosurface:
    case ShapeType::JuliaFractal: {
      const Ray l = local_ray(p, g, r);
      const Vec3 q = l.o + l.d * t;
      const Vec3 ln = local_normal(p, g, q);
      const double len = length(ln);
      const Vec3 n = len > 0 ? ln / len : Vec3(1);  // no normal: the bound on every axis
      return to_world({q, vabs(n) * implicit_distance(p, g, q) + vabs(q) * rounding_gamma(1)});
    }
    case ShapeType::Csg:
      break;  // never a leaf
  }
  // Fallback: o + d t with t good to a few roundings.
  const Vec3 q = r.o + r.d * t;
  return {q, (vabs(r.o) + vabs(r.d * t)) * rounding_gamma(5)};
}

Vec3 geometric_normal(const Primitive& p, const Geometry& g, Vec3 point) {
  Vec3 n;
  switch (p.type) {
    case ShapeType::Sphere:
      n = normalize(point - p.a);
      break;
    case ShapeType::Box:
      n = box_normal(p.a, p.b, point);
      break;
    case ShapeType::Triangle:
    case ShapeType::SmoothTriangle:
      n = normalize(cross(p.b - p.a, p.c - p.a));
      break;
    case ShapeType::Plane:
      n = p.a;
      break;
    case ShapeType::Csg:
      n = {0, 0, 1};
      break;  // never a leaf
    default: {
      n = normalize(world_normal(p, g, local_normal(p, g, local_point(p, g, point))));
      break;
    }
  }
  return p.inverse() ? -n : n;
}

namespace {

// POV-Ray's smooth height field normal: the four vertex normals of the cell, each taken to
// world space and normalised, mixed bilinearly.
Vec3 smooth_height_field_normal(const Primitive& p, const Geometry& g, Vec3 point) {
  const HeightFieldShape& h = *g.height_fields[p.extra];
  int x, z;
  double fx, fz;
  height_field_cell(h, local_point(p, g, point), x, z, fx, fz);
  Vec3 n[4];
  for (int i = 0; i < 4; ++i) {
    const Vec3 v =
        world_normal(p, g, h.normals[static_cast<std::size_t>(z + i / 2) * h.nx + x + i % 2]);
    const double len = length(v);
    n[i] = len > 0 ? v / len : Vec3(0, 1, 0);
  }
  const Vec3 s = (n[0] * (1 - fx) + n[1] * fx) * (1 - fz) + (n[2] * (1 - fx) + n[3] * fx) * fz;
  const double len = length(s);
  return len > 0 ? s / len : geometric_normal(p, g, point);
}

}  // namespace

Vec3 surface_normal(const Primitive& p, const Geometry& g, Vec3 point) {
  if (p.type == ShapeType::HeightField && g.height_fields[p.extra]->smooth) {
    const Vec3 n = smooth_height_field_normal(p, g, point);
    return p.inverse() ? -n : n;
  }
  if (p.type != ShapeType::SmoothTriangle) return geometric_normal(p, g, point);
  // Barycentric weights of the point, then the interpolated vertex normals.
  const Vec3 e1 = p.b - p.a, e2 = p.c - p.a, q = point - p.a;
  const Vec3 n = cross(e1, e2);
  const double area = dot(n, n);
  const double w1 = dot(cross(q, e2), n) / area, w2 = dot(cross(e1, q), n) / area;
  const Vec3* vn = &g.normals[p.extra];
  Vec3 s = vn[0] * (1 - w1 - w2) + vn[1] * w1 + vn[2] * w2;
  if (length(s) == 0) s = n;
  s = normalize(s);
  return p.inverse() ? -s : s;
}

Bounds primitive_bounds(const Primitive& p, const Geometry& g) {
  if (p.inverse()) return infinite_bounds();  // the outside of a shape is unbounded
  const Transform* t = p.transform >= 0 ? &g.transforms[p.transform] : nullptr;
  Bounds b;
  switch (p.type) {
    case ShapeType::Sphere:
      b.extend(p.a - Vec3(p.radius));
      b.extend(p.a + Vec3(p.radius));
      break;
    case ShapeType::Box:
      b.extend(p.a);
      b.extend(p.b);
      break;
    case ShapeType::Triangle:
    case ShapeType::SmoothTriangle:
      b.extend(p.a);
      b.extend(p.b);
      b.extend(p.c);
      break;
    case ShapeType::TransformedSphere:
      b = transformed_bounds(t, p.a - Vec3(p.radius), p.a + Vec3(p.radius));
      break;
    case ShapeType::TransformedBox:
      b = transformed_bounds(t, p.a, p.b);
      break;
    case ShapeType::Cylinder:
    case ShapeType::Cone: {
      const double r2 = p.type == ShapeType::Cylinder ? p.radius : p.radius2;
      const Vec3 lo = vmin(p.a - Vec3(p.radius), p.b - Vec3(r2));
      const Vec3 hi = vmax(p.a + Vec3(p.radius), p.b + Vec3(r2));
      b = transformed_bounds(t, lo, hi);
      break;
    }
    case ShapeType::Disc:
      b = transformed_bounds(t, p.a - Vec3(p.radius), p.a + Vec3(p.radius));
      break;
    case ShapeType::Torus: {
      const double R = p.radius + p.radius2;
      b = transformed_bounds(t, {-R, -p.radius2, -R}, {R, p.radius2, R});
      break;
    }
    case ShapeType::Plane:
    case ShapeType::Poly:  // most of POV-Ray's polynomial surfaces are unbounded
      b = infinite_bounds();
      break;
    case ShapeType::Glyph: {
      const GlyphOutline& o = *g.glyphs[p.extra];
      b = transformed_bounds(t, {o.x_min, o.y_min, 0}, {o.x_max, o.y_max, p.radius});
      break;
    }
    case ShapeType::Prism:
    case ShapeType::Lathe:
    case ShapeType::Sor:
    case ShapeType::Superellipsoid:
    case ShapeType::Isosurface:
    case ShapeType::JuliaFractal: {
      Vec3 lo, hi;
      swept_box(p, g, lo, hi);
      b = transformed_bounds(t, lo, hi);
      break;
    }
    case ShapeType::Blob: {
      const BlobShape& s = *g.blobs[p.extra];
      b = transformed_bounds(t, s.lo, s.hi);
      break;
    }
    case ShapeType::HeightField: {
      const HeightFieldShape& h = *g.height_fields[p.extra];
      b = transformed_bounds(t, {0, h.bottom, 0}, {h.nx - 1.0, h.top, h.nz - 1.0});
      break;
    }
    case ShapeType::Polygon: {
      const PolygonShape& s = *g.polygons[p.extra];
      b = transformed_bounds(t, {s.lo.x, s.lo.y, 0}, {s.hi.x, s.hi.y, 0});
      break;
    }
    case ShapeType::Csg:
      b = g.csg[p.extra].bounds;
      break;
  }
  return b;
}

}  // namespace dispatcher::builtin
