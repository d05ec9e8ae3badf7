// The four shapes and their ray intersections. A Primitive is one shape instance in world
// space, a plain struct the BVH leaves point into; intersection is a switch on its type, so
// the inner loop has no virtual calls. Spheres and boxes under transforms that would change
// their shape (non-uniform scale, rotated boxes) are intersected in object space.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "adapters/builtin/vecmath.h"

namespace dispatcher::builtin {

struct Ray {
  Vec3 o, d;  // d is unit length for world-space rays
};

struct Bounds {
  Vec3 lo{std::numeric_limits<double>::infinity()};
  Vec3 hi{-std::numeric_limits<double>::infinity()};
  void extend(Vec3 p) { lo = vmin(lo, p); hi = vmax(hi, p); }
  void extend(const Bounds& b) { lo = vmin(lo, b.lo); hi = vmax(hi, b.hi); }
  Vec3 centroid() const { return (lo + hi) * 0.5; }
  double surface_area() const {
    const Vec3 e = hi - lo;
    if (e.x < 0) return 0;
    return 2 * (e.x * e.y + e.y * e.z + e.z * e.x);
  }
};

enum class ShapeType : std::uint8_t {
  Sphere,             // a = centre, radius
  TransformedSphere,  // object-space centre and radius, transform
  Box,                // a = min corner, b = max corner
  TransformedBox,     // object-space corners, transform
  Triangle,           // a, b, c
  Plane,              // a = unit normal, radius = distance: dot(a, p) = radius
};

struct Primitive {
  ShapeType type = ShapeType::Sphere;
  bool casts_shadow = true;
  std::uint32_t material = 0;
  std::int32_t transform = -1;  // index into the world's transforms (Transformed* only)
  Vec3 a, b, c;
  double radius = 0;
};

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Nearest root of a sphere in (0, tmax), or kInfinity. d need not be unit length. The
// closest-approach form keeps precision when the sphere is far away or small (pbrt-v4).
inline double intersect_sphere(Vec3 center, double radius, Vec3 o, Vec3 d, double tmax) {
  const Vec3 f = o - center;
  const double a = dot(d, d);
  const double tc = -dot(f, d) / a;  // parameter of the closest approach
  const Vec3 l = f + d * tc;
  const double disc = radius * radius - dot(l, l);
  if (disc < 0) return kInfinity;
  const double h = std::sqrt(disc / a);
  const double t0 = tc - h, t1 = tc + h;
  if (t0 > 0 && t0 < tmax) return t0;
  if (t1 > 0 && t1 < tmax) return t1;
  return kInfinity;
}

// Slab test; a zero direction component gives ±inf or NaN, which the comparisons ignore.
inline double intersect_box(Vec3 lo, Vec3 hi, Vec3 o, Vec3 d, double tmax) {
  double t0 = 0, t1 = tmax;
  bool inside_start = true;  // t0 stayed 0: the origin is inside, the exit is the hit
  for (int i = 0; i < 3; ++i) {
    const double inv = 1 / d[i];
    double tn = (lo[i] - o[i]) * inv, tf = (hi[i] - o[i]) * inv;
    if (tn > tf) std::swap(tn, tf);
    if (tn > t0) { t0 = tn; inside_start = false; }
    if (tf < t1) t1 = tf;
    if (!(t0 <= t1)) return kInfinity;
  }
  if (!inside_start) return t0 > 0 && t0 < tmax ? t0 : kInfinity;
  return t1 > 0 && t1 < tmax ? t1 : kInfinity;
}

// Watertight ray/triangle intersection (Woop, Benthin and Wald 2013, as in pbrt-v4): no ray
// slips through the shared edge of two triangles.
inline double intersect_triangle(Vec3 p0, Vec3 p1, Vec3 p2, Vec3 o, Vec3 d, double tmax) {
  // Permute so that z is the dominant direction axis, then shear the ray to +z.
  const Vec3 ad(std::abs(d.x), std::abs(d.y), std::abs(d.z));
  const int kz = ad.x > ad.y ? (ad.x > ad.z ? 0 : 2) : (ad.y > ad.z ? 1 : 2);
  const int kx = kz == 2 ? 0 : kz + 1, ky = kx == 2 ? 0 : kx + 1;
  Vec3 a = p0 - o, b = p1 - o, c = p2 - o;
  a = {a[kx], a[ky], a[kz]};
  b = {b[kx], b[ky], b[kz]};
  c = {c[kx], c[ky], c[kz]};
  const Vec3 dp(d[kx], d[ky], d[kz]);
  const double sx = -dp.x / dp.z, sy = -dp.y / dp.z, sz = 1 / dp.z;
  a.x += sx * a.z; a.y += sy * a.z;
  b.x += sx * b.z; b.y += sy * b.z;
  c.x += sx * c.z; c.y += sy * c.z;
  const double e0 = b.x * c.y - b.y * c.x;
  const double e1 = c.x * a.y - c.y * a.x;
  const double e2 = a.x * b.y - a.y * b.x;
  if ((e0 < 0 || e1 < 0 || e2 < 0) && (e0 > 0 || e1 > 0 || e2 > 0)) return kInfinity;
  const double det = e0 + e1 + e2;
  if (det == 0) return kInfinity;
  const double tscaled = (e0 * a.z + e1 * b.z + e2 * c.z) * sz;
  const double t = tscaled / det;
  return t > 0 && t < tmax ? t : kInfinity;
}

inline double intersect_plane(Vec3 n, double dist, Vec3 o, Vec3 d, double tmax) {
  const double denom = dot(n, d);
  if (denom == 0) return kInfinity;
  const double t = (dist - dot(n, o)) / denom;
  return t > 0 && t < tmax ? t : kInfinity;
}

// Ray parameter of the nearest hit in (0, tmax), or kInfinity.
inline double intersect(const Primitive& p, const std::vector<Transform>& xf, const Ray& r,
                        double tmax) {
  switch (p.type) {
    case ShapeType::Sphere: return intersect_sphere(p.a, p.radius, r.o, r.d, tmax);
    case ShapeType::Box: return intersect_box(p.a, p.b, r.o, r.d, tmax);
    case ShapeType::Triangle: return intersect_triangle(p.a, p.b, p.c, r.o, r.d, tmax);
    case ShapeType::Plane: return intersect_plane(p.a, p.radius, r.o, r.d, tmax);
    case ShapeType::TransformedSphere:
    case ShapeType::TransformedBox: {
      // The object-space ray keeps the world ray's parameter t (its direction is not unit).
      const Matrix34& inv = xf[p.transform].inv;
      const Vec3 o = inv.point(r.o), d = inv.vector(r.d);
      return p.type == ShapeType::TransformedSphere ? intersect_sphere(p.a, p.radius, o, d, tmax)
                                                    : intersect_box(p.a, p.b, o, d, tmax);
    }
  }
  return kInfinity;
}

// Outward unit normal at a point on the surface (triangles: by the right-hand rule on a, b,
// c; the integrator treats triangles and planes as two-sided).
Vec3 surface_normal(const Primitive& p, const std::vector<Transform>& xf, Vec3 point);

// World-space bounds of a bounded primitive.
Bounds primitive_bounds(const Primitive& p, const std::vector<Transform>& xf);

}  // namespace dispatcher::builtin
