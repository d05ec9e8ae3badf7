// The shapes and their ray intersections. A Primitive is one shape instance, a plain struct
// the BVH leaves point into; intersection is a switch on its type, so the inner loop has no
// virtual calls. Spheres, boxes and triangles without a shape-changing transform live in world
// space; the other shapes are intersected in their own space through a transform. Every
// shape can list all its crossings of a ray and say whether a point is inside it, which is
// what CSG (csg.h) is built from.
#pragma once

#include "adapters/builtin/geometry/blob.h"
#include "adapters/builtin/geometry/glyph.h"
#include "adapters/builtin/geometry/height_field.h"
#include "adapters/builtin/geometry/isosurface.h"
#include "adapters/builtin/geometry/julia_fractal.h"
#include "adapters/builtin/geometry/polygon.h"
#include "adapters/builtin/geometry/polynomial.h"
#include "adapters/builtin/geometry/swept.h"
#include "adapters/builtin/geometry/vecmath.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace dispatcher::builtin {

struct Primitive;

struct Ray {
  Vec3 o, d;  // d is unit length for world-space rays
  // A triangle this ray cannot meet: the one it leaves, when it goes away from its plane
  // (world.h, spawn_ray). The tracer may pass over it without a test.
  const Primitive* leaving = nullptr;
};

struct Bounds {
  Vec3 lo{std::numeric_limits<double>::infinity()};
  Vec3 hi{-std::numeric_limits<double>::infinity()};
  void extend(Vec3 p) {
    lo = vmin(lo, p);
    hi = vmax(hi, p);
  }
  void extend(const Bounds& b) {
    lo = vmin(lo, b.lo);
    hi = vmax(hi, b.hi);
  }
  Vec3 centroid() const { return (lo + hi) * 0.5; }
  double surface_area() const {
    const Vec3 e = hi - lo;
    if (e.x < 0) return 0;
    return 2 * (e.x * e.y + e.y * e.z + e.z * e.x);
  }
  bool is_finite() const {
    return std::isfinite(lo.x) && std::isfinite(lo.y) && std::isfinite(lo.z) &&
           std::isfinite(hi.x) && std::isfinite(hi.y) && std::isfinite(hi.z);
  }
};

enum class ShapeType : std::uint8_t {
  Sphere,             // a = centre, radius
  TransformedSphere,  // object-space centre and radius, transform
  Box,                // a = min corner, b = max corner
  TransformedBox,     // object-space corners, transform
  Triangle,           // a, b, c
  SmoothTriangle,     // a, b, c; normals[extra .. extra + 2]
  Plane,              // a = unit normal, radius = distance: dot(a, p) = radius
  Cylinder,           // object space: a = base, b = cap, radius; transform may be -1
  Cone,               // object space: a = base, radius; b = cap, radius2
  Disc,               // object space: a = centre, b = unit normal, radius, radius2 = hole
  Torus,              // object space: radius = major, radius2 = minor, about y
  Poly,               // object space: geometry.polys[extra] = 0, inside where negative
  Glyph,              // object space: geometry.glyphs[extra] extruded to z = radius
  Prism,              // object space: geometry.prisms[extra]
  Lathe,              // object space: geometry.lathes[extra]
  Sor,                // object space: geometry.sors[extra]
  Superellipsoid,     // object space: radius = e, radius2 = n
  Blob,               // object space: geometry.blobs[extra]
  HeightField,        // grid space (height_field.h): geometry.height_fields[extra]
  Polygon,            // plane space, z = 0: geometry.polygons[extra]
  Isosurface,         // object space: geometry.isosurfaces[extra]
  JuliaFractal,       // object space: geometry.julia_fractals[extra]
  Csg,                // geometry.csg[extra]
};

// Per-primitive flags.
enum : std::uint8_t {
  kCastsShadow = 1,
  kNoImage = 2,       // invisible to camera rays
  kNoReflection = 4,  // invisible to reflected rays
  kInverse = 8,       // inside and outside swapped (CSG difference, `inverse`)
  kOpen = 16,         // cylinder and cone without end caps
  kDoubleIlluminate = 32,
  kNoRadiosity = 64,  // invisible to rays after a diffuse bounce (path model), never sampled
};

constexpr std::uint32_t kNoUv = std::numeric_limits<std::uint32_t>::max();

struct Primitive {
  ShapeType type = ShapeType::Sphere;
  std::uint8_t flags = kCastsShadow;
  std::uint32_t texture = 0;    // the world's textures (and materials)
  std::uint32_t interior = 0;   // the world's interiors
  std::int32_t transform = -1;  // the geometry's transforms (-1: none)
  std::uint32_t extra = 0;      // SmoothTriangle: first normal; Csg: node
  // Triangles of a mesh with a uv-mapped texture: the first of their three uv coordinates in
  // the geometry's uvs (kNoUv: (0, 0) at every corner).
  std::uint32_t uv = kNoUv;
  Vec3 a, b, c;
  double radius = 0, radius2 = 0;
  bool casts_shadow() const { return flags & kCastsShadow; }
  bool inverse() const { return flags & kInverse; }
};

// A CSG node. Difference is an intersection whose later children are inverse; inverting
// a node swaps union/merge and intersection (De Morgan), so inversion lives in the leaves.
struct CsgNode {
  // Bounded: the children before clip_from are seen only along rays that meet one of the
  // others (POV-Ray's bounded_by on a surface without bounds of its own, a polynomial).
  enum class Op : std::uint8_t { Union, Merge, Intersection, Bounded };
  Op op = Op::Union;
  std::vector<Primitive> children;
  // Children from this index on only clip (clipped_by) or bound (Bounded): they decide where
  // the others' crossings are kept, and have none of their own.
  std::size_t clip_from = std::numeric_limits<std::size_t>::max();
  Bounds bounds;
};

// What primitives refer to by index.
struct Geometry {
  std::vector<Transform> transforms;
  std::vector<Vec3> normals;
  std::vector<Vec3> uvs;  // (u, v, 0), three per uv-mapped triangle
  std::vector<CsgNode> csg;
  std::vector<std::shared_ptr<const Polynomial>> polys;
  std::vector<std::shared_ptr<const GlyphOutline>> glyphs;
  std::vector<std::shared_ptr<const PrismShape>> prisms;
  std::vector<std::shared_ptr<const LatheShape>> lathes;
  std::vector<std::shared_ptr<const SorShape>> sors;
  std::vector<std::shared_ptr<const BlobShape>> blobs;
  std::vector<std::shared_ptr<const HeightFieldShape>> height_fields;
  std::vector<std::shared_ptr<const PolygonShape>> polygons;
  std::vector<std::shared_ptr<const IsosurfaceShape>> isosurfaces;
  std::vector<std::shared_ptr<const JuliaFractalShape>> julia_fractals;
};

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// A crossing of a ray with a leaf shape, from CSG evaluation.
struct Crossing {
  double t = kInfinity;
  const Primitive* leaf = nullptr;
};

// Nearest root of a sphere in (tmin, tmax), or kInfinity. d need not be unit length. The
// closest-approach form keeps precision when the sphere is far away or small (pbrt-v4).
inline double intersect_sphere(Vec3 center, double radius, Vec3 o, Vec3 d, double tmin,
                               double tmax) {
  const Vec3 f = o - center;
  const double a = dot(d, d);
  const double tc = -dot(f, d) / a;  // parameter of the closest approach
  const Vec3 l = f + d * tc;
  const double disc = radius * radius - dot(l, l);
  if (disc < 0) return kInfinity;
  const double h = std::sqrt(disc / a);
  const double t0 = tc - h, t1 = tc + h;
  if (t0 > tmin && t0 < tmax) return t0;
  if (t1 > tmin && t1 < tmax) return t1;
  return kInfinity;
}

// Where a ray meets the plane coordinate i = `bound`, computed as POV-Ray computes both a
// box's faces and a plane's crossing, so a face that lies in a plane meets the ray at the
// very same t (and the plane, tested first as in POV-Ray, shows where they coincide).
inline double slab_t(double bound, double o, double d) { return (bound - o) / d; }

// Slab test; a zero direction component gives ±inf or NaN, which the comparisons ignore.
inline double intersect_box(Vec3 lo, Vec3 hi, Vec3 o, Vec3 d, double tmin, double tmax) {
  double t0 = -kInfinity, t1 = kInfinity;
  for (int i = 0; i < 3; ++i) {
    double tn = slab_t(lo[i], o[i], d[i]), tf = slab_t(hi[i], o[i], d[i]);
    if (tn > tf) std::swap(tn, tf);
    if (tn > t0) t0 = tn;
    if (tf < t1) t1 = tf;
    if (!(t0 <= t1)) return kInfinity;
  }
  if (t0 > tmin && t0 < tmax) return t0;
  if (t1 > tmin && t1 < tmax) return t1;
  return kInfinity;
}

// A ray's crossing of a triangle's plane inside the triangle: the parameter, the barycentric
// weights of the vertices and a bound on the rounding error of t.
struct TriangleCrossing {
  double t = kInfinity;
  double b0 = 0, b1 = 0, b2 = 0;
  double t_error = 0;
};

// Watertight ray/triangle intersection (Woop, Benthin and Wald 2013, as in pbrt-v4): no ray
// slips through the shared edge of two triangles. False when the ray misses.
inline bool cross_triangle(Vec3 p0, Vec3 p1, Vec3 p2, Vec3 o, Vec3 d, TriangleCrossing& out) {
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
  a.x += sx * a.z;
  a.y += sy * a.z;
  b.x += sx * b.z;
  b.y += sy * b.z;
  c.x += sx * c.z;
  c.y += sy * c.z;
  const double e0 = b.x * c.y - b.y * c.x;
  const double e1 = c.x * a.y - c.y * a.x;
  const double e2 = a.x * b.y - a.y * b.x;
  if ((e0 < 0 || e1 < 0 || e2 < 0) && (e0 > 0 || e1 > 0 || e2 > 0)) return false;
  const double det = e0 + e1 + e2;
  if (det == 0) return false;
  a.z *= sz;
  b.z *= sz;
  c.z *= sz;
  const double inv_det = 1 / det;
  out.t = (e0 * a.z + e1 * b.z + e2 * c.z) * inv_det;
  out.b0 = e0 * inv_det;
  out.b1 = e1 * inv_det;
  out.b2 = e2 * inv_det;
  // How far rounding can have moved t (pbrt-v4, section 6.8.7): from the errors of the
  // sheared coordinates through the edge functions to t. A hit closer than that may lie
  // behind the origin, so callers reject it.
  const double max_z = std::max({std::abs(a.z), std::abs(b.z), std::abs(c.z)});
  const double max_x = std::max({std::abs(a.x), std::abs(b.x), std::abs(c.x)});
  const double max_y = std::max({std::abs(a.y), std::abs(b.y), std::abs(c.y)});
  const double max_e = std::max({std::abs(e0), std::abs(e1), std::abs(e2)});
  const double delta_z = rounding_gamma(3) * max_z;
  const double delta_x = rounding_gamma(5) * (max_x + max_z);
  const double delta_y = rounding_gamma(5) * (max_y + max_z);
  const double delta_e =
      2 * (rounding_gamma(2) * max_x * max_y + delta_y * max_x + delta_x * max_y);
  out.t_error = 3 * (rounding_gamma(3) * max_e * max_z + delta_e * max_z + delta_z * max_e) *
                std::abs(inv_det);
  return true;
}

// Whether crossing x (from cross_triangle) is a hit in (tmin, tmax): beyond its own error.
inline bool triangle_hit_in(const TriangleCrossing& x, double tmin, double tmax) {
  return x.t > tmin && x.t > x.t_error && x.t < tmax;
}

inline double intersect_triangle(Vec3 p0, Vec3 p1, Vec3 p2, Vec3 o, Vec3 d, double tmin,
                                 double tmax) {
  TriangleCrossing x;
  if (!cross_triangle(p0, p1, p2, o, d, x)) return kInfinity;
  return triangle_hit_in(x, tmin, tmax) ? x.t : kInfinity;
}

inline double intersect_plane(Vec3 n, double dist, Vec3 o, Vec3 d, double tmin, double tmax) {
  const double denom = dot(n, d);
  if (denom == 0) return kInfinity;
  const double t = (dist - dot(n, o)) / denom;
  return t > tmin && t < tmax ? t : kInfinity;
}

// The roots of a leaf shape along the ray (unsorted), at most kMaxLeafRoots: every one for the
// shapes of at most four, the nearest in (tmin, tmax) for a glyph, prism, lathe, sor,
// superellipsoid, blob and height field (which may have more; the others may return some
// outside it). A blob's crossings nearer than 0.01 along a unit direction are dropped, as
// POV-Ray drops them. Returns how many.
constexpr int kMaxLeafRoots = 16;
int leaf_roots(const Primitive& p, const Geometry& g, const Ray& r, double tmin, double tmax,
               double t[kMaxLeafRoots]);

// Whether a point is inside a primitive (its inverse flag applied; CSG nodes recursively).
bool inside(const Primitive& p, const Geometry& g, Vec3 point);

// Ray parameter of the nearest hit in (tmin, tmax), or kInfinity; `leaf` receives the leaf
// that was hit (the primitive itself unless it is a CSG node).
double intersect(const Primitive& p, const Geometry& g, const Ray& r, double tmin, double tmax,
                 const Primitive** leaf = nullptr);
inline double intersect(const Primitive& p, const Geometry& g, const Ray& r, double tmax) {
  return intersect(p, g, r, 0, tmax);
}

// A hit point and a bound on its absolute error per axis: the exact intersection lies within
// point +- error. Spawned rays step off the surface by that much (world.h, spawn_origin).
struct SurfacePoint {
  Vec3 point, error;
};

// The point of triangle p at crossing x: the barycentric interpolation of its vertices, with
// an error of gamma(7) of its terms (pbrt-v4).
inline SurfacePoint triangle_point(const Primitive& p, const TriangleCrossing& x) {
  const Vec3 t0 = p.a * x.b0, t1 = p.b * x.b1, t2 = p.c * x.b2;
  return {t0 + t1 + t2, (vabs(t0) + vabs(t1) + vabs(t2)) * rounding_gamma(7)};
}

// The point where ray r meets `leaf` at parameter t (found by intersect), refined onto the
// surface where the shape allows it, with its error bound (SUBSET.md, "Numerical
// robustness", lists the bound of each shape).
SurfacePoint surface_point(const Primitive& leaf, const Geometry& g, const Ray& r, double t);

// Outward unit normal of a leaf at a point on its surface, flipped for inverse leaves
// (triangles: by the right-hand rule on a, b, c; smooth triangles interpolate their normals).
Vec3 surface_normal(const Primitive& leaf, const Geometry& g, Vec3 point);
// The geometric normal, without smoothing (flipped for inverse leaves).
Vec3 geometric_normal(const Primitive& leaf, const Geometry& g, Vec3 point);

// World-space bounds (infinite for planes and CSG nodes that contain an unbounded part).
Bounds primitive_bounds(const Primitive& p, const Geometry& g);

}  // namespace dispatcher::builtin
