// The built-in engine's shapes and BVH: hits, normals, no self-intersection after offsetting,
// watertight triangle edges, and the BVH finding exactly what brute force finds.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "adapters/builtin/bvh.h"
#include "adapters/builtin/parser.h"
#include "adapters/builtin/shapes.h"
#include "adapters/builtin/world.h"

namespace dispatcher::builtin {
namespace {

const std::vector<Transform> kNoTransforms;

Primitive sphere(Vec3 c, double r) {
  Primitive p;
  p.type = ShapeType::Sphere;
  p.a = c;
  p.radius = r;
  return p;
}

Primitive box(Vec3 lo, Vec3 hi) {
  Primitive p;
  p.type = ShapeType::Box;
  p.a = lo;
  p.b = hi;
  return p;
}

Primitive triangle(Vec3 a, Vec3 b, Vec3 c) {
  Primitive p;
  p.type = ShapeType::Triangle;
  p.a = a;
  p.b = b;
  p.c = c;
  return p;
}

void expect_vec(Vec3 got, Vec3 want, double tol = 1e-12) {
  EXPECT_NEAR(got.x, want.x, tol);
  EXPECT_NEAR(got.y, want.y, tol);
  EXPECT_NEAR(got.z, want.z, tol);
}

TEST(BuiltinShapes, Sphere) {
  const Primitive s = sphere({0, 0, 5}, 1);
  const Ray r{{0, 0, 0}, {0, 0, 1}};
  EXPECT_DOUBLE_EQ(intersect(s, kNoTransforms, r, kInfinity), 4);
  EXPECT_EQ(intersect(s, kNoTransforms, r, 3.9), kInfinity);  // beyond tmax
  expect_vec(surface_normal(s, kNoTransforms, {0, 0, 4}), {0, 0, -1});
  // From inside: the far side.
  const Ray inside{{0, 0, 5}, {1, 0, 0}};
  EXPECT_DOUBLE_EQ(intersect(s, kNoTransforms, inside, kInfinity), 1);
  // Miss.
  EXPECT_EQ(intersect(s, kNoTransforms, Ray{{0, 2, 0}, {0, 0, 1}}, kInfinity), kInfinity);
  // Behind the origin.
  EXPECT_EQ(intersect(s, kNoTransforms, Ray{{0, 0, 10}, {0, 0, 1}}, kInfinity), kInfinity);
}

TEST(BuiltinShapes, BoxFacesAndInside) {
  const Primitive b = box({-1, -1, -1}, {1, 2, 3});
  const Ray r{{0, 0, -5}, {0, 0, 1}};
  EXPECT_DOUBLE_EQ(intersect(b, kNoTransforms, r, kInfinity), 4);
  expect_vec(surface_normal(b, kNoTransforms, {0, 0, -1}), {0, 0, -1});
  expect_vec(surface_normal(b, kNoTransforms, {0.5, 2, 1}), {0, 1, 0});
  const Ray inside{{0, 0, 0}, {1, 0, 0}};
  EXPECT_DOUBLE_EQ(intersect(b, kNoTransforms, inside, kInfinity), 1);
  // Axis-parallel ray outside the slab: no NaN trouble.
  EXPECT_EQ(intersect(b, kNoTransforms, Ray{{5, 0, -5}, {0, 0, 1}}, kInfinity), kInfinity);
  // Ray along a face plane's direction starting on the boundary value of another axis.
  EXPECT_DOUBLE_EQ(intersect(b, kNoTransforms, Ray{{-1, 0, -5}, {0, 0, 1}}, kInfinity), 4);
}

TEST(BuiltinShapes, TriangleAndPlane) {
  const Primitive t = triangle({0, 0, 1}, {1, 0, 1}, {0, 1, 1});
  EXPECT_DOUBLE_EQ(intersect(t, kNoTransforms, Ray{{0.2, 0.2, 0}, {0, 0, 1}}, kInfinity), 1);
  EXPECT_EQ(intersect(t, kNoTransforms, Ray{{0.8, 0.8, 0}, {0, 0, 1}}, kInfinity), kInfinity);
  expect_vec(surface_normal(t, kNoTransforms, {0.2, 0.2, 1}), {0, 0, 1});
  Primitive p;
  p.type = ShapeType::Plane;
  p.a = {0, 1, 0};
  p.radius = -2;
  const Ray down{{0, 3, 0}, normalize(Vec3{1, -1, 0})};
  EXPECT_NEAR(intersect(p, kNoTransforms, down, kInfinity), 5 * std::sqrt(2.0), 1e-12);
  EXPECT_EQ(intersect(p, kNoTransforms, Ray{{0, 3, 0}, {1, 0, 0}}, kInfinity), kInfinity);
}

// Two triangles sharing an edge: rays through points on the edge hit at least one of them.
TEST(BuiltinShapes, TrianglesAreWatertight) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 2000; ++i) {
    // Nearly planar, facing the rays: c and d lie on opposite sides of the edge a-b as
    // seen from every ray origin, so no ray may pass between the two.
    auto z = [&] { return 0.2 * u(rng) - 0.1; };
    const Vec3 a{u(rng) - 1, 0.3 * u(rng), z()}, b{u(rng) + 0.5, 0.3 * u(rng), z()};
    const Vec3 c{u(rng), 1 + u(rng), z()}, d{u(rng), -1 - u(rng), z()};
    const Primitive t1 = triangle(a, b, c), t2 = triangle(b, a, d);
    const double s = u(rng);
    const Vec3 on_edge = a + (b - a) * s;
    const Vec3 o{u(rng) * 4 - 2, u(rng) * 4 - 2, -5};
    const Ray r{o, normalize(on_edge - o)};
    const bool hit = intersect(t1, kNoTransforms, r, kInfinity) < kInfinity ||
                     intersect(t2, kNoTransforms, r, kInfinity) < kInfinity;
    EXPECT_TRUE(hit) << "ray " << i << " slipped through the shared edge";
  }
}

// pbrt-v4's re-intersection test: leave a surface, offset as the integrator does, and never
// hit the same surface again on the way out.
TEST(BuiltinShapes, OffsetRaysDoNotSelfIntersect) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 5000; ++i) {
    const Vec3 c{u(rng) * 2000 - 1000, u(rng) * 2000 - 1000, u(rng) * 2000 - 1000};
    const double radius = std::pow(10.0, u(rng) * 6 - 3);
    const Primitive s = sphere(c, radius);
    const Vec3 o{c.x + radius * 4, c.y + u(rng), c.z - radius * 3};
    const Ray in{o, normalize(c + Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5) * radius - o)};
    const double t = intersect(s, kNoTransforms, in, kInfinity);
    if (t == kInfinity) continue;
    const Vec3 p = in.o + in.d * t;
    const Vec3 n = surface_normal(s, kNoTransforms, p);
    Vec3 d = normalize(Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5));
    if (dot(d, n) < 0) d = -d;
    const Ray out{p + n * ray_offset(p), d};
    EXPECT_EQ(intersect(s, kNoTransforms, out, kInfinity), kInfinity) << i;
  }
}

TEST(BuiltinShapes, TransformedSphereAndBoxThroughTheWorld) {
  Parser parser;
  const Scene scene = parser.parse_string(
      "camera { location <0, 0, -10> look_at 0 }\n"
      "sphere { 0, 1 scale <2, 1, 1> }\n"          // ellipsoid: x in [-2, 2]
      "box { -1, 1 rotate z*45 translate y*5 }\n",  // a diamond around y = 5
      "t.pov");
  const World w(scene, 64, 48);
  Hit h;
  ASSERT_TRUE(w.intersect(Ray{{-10, 0, 0}, {1, 0, 0}}, kInfinity, h));
  EXPECT_NEAR(h.t, 8, 1e-12);
  expect_vec(h.normal, {-1, 0, 0});
  ASSERT_TRUE(w.intersect(Ray{{0, 0, -10}, {0, 0, 1}}, kInfinity, h));
  EXPECT_NEAR(h.t, 9, 1e-12);
  // The rotated box's corner points down at y = 5 - sqrt(2).
  ASSERT_TRUE(w.intersect(Ray{{0, 2, 0.5}, {0, 1, 0}}, kInfinity, h));
  EXPECT_NEAR(h.t, 3 - std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(h.normal.y, -std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(std::abs(h.normal.x), std::sqrt(0.5), 1e-12);
  // From inside the ellipsoid: its far side, with the outward normal.
  ASSERT_TRUE(w.intersect(Ray{{0, 0, 0.5}, {0, 1, 0}}, kInfinity, h));
  EXPECT_NEAR(h.t, std::sqrt(0.75), 1e-12);
  EXPECT_GT(h.normal.y, 0);
}

TEST(BuiltinBVH, MatchesBruteForce) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-10, 10), r(0.05, 1.0);
  std::vector<Primitive> prims;
  for (int i = 0; i < 600; ++i) prims.push_back(sphere({u(rng), u(rng), u(rng)}, r(rng)));
  for (int i = 0; i < 100; ++i) {
    const Vec3 lo{u(rng), u(rng), u(rng)};
    prims.push_back(box(lo, lo + Vec3(r(rng), r(rng), r(rng))));
    const Vec3 a{u(rng), u(rng), u(rng)};
    prims.push_back(triangle(a, a + Vec3(r(rng), 0, 0), a + Vec3(0, r(rng), r(rng))));
  }
  // Many primitives with the same centroid must still build.
  for (int i = 0; i < 20; ++i) prims.push_back(sphere({3, 3, 3}, 0.1 + 0.01 * i));
  std::vector<Bounds> bounds;
  for (const Primitive& p : prims) bounds.push_back(primitive_bounds(p, kNoTransforms));
  BVH bvh;
  std::vector<std::uint32_t> order;
  bvh.build(bounds, order);
  ASSERT_EQ(order.size(), prims.size());
  std::vector<Primitive> sorted;
  for (std::uint32_t i : order) sorted.push_back(prims[i]);
  int hits = 0;
  for (int i = 0; i < 4000; ++i) {
    const Ray ray{{u(rng) * 2, u(rng) * 2, u(rng) * 2},
                  normalize(Vec3(u(rng), u(rng), u(rng)))};
    double brute = kInfinity;
    for (const Primitive& p : prims) brute = std::min(brute, intersect(p, kNoTransforms, ray, brute));
    double best = kInfinity;
    bvh.traverse(ray, best, [&](std::uint32_t k, double& tmax) {
      const double t = intersect(sorted[k], kNoTransforms, ray, tmax);
      if (t < tmax) tmax = t;
      return false;
    });
    EXPECT_EQ(best, brute) << "ray " << i;
    if (brute < kInfinity) ++hits;
  }
  EXPECT_GT(hits, 500);  // the test must exercise hits, not only misses
}

TEST(BuiltinBVH, EmptyAndSingle) {
  BVH bvh;
  std::vector<std::uint32_t> order;
  bvh.build({}, order);
  double t = kInfinity;
  bool called = false;
  bvh.traverse(Ray{{0, 0, 0}, {0, 0, 1}}, t, [&](std::uint32_t, double&) {
    called = true;
    return false;
  });
  EXPECT_FALSE(called);
  bvh.build({primitive_bounds(sphere({0, 0, 5}, 1), kNoTransforms)}, order);
  bvh.traverse(Ray{{0, 0, 0}, {0, 0, 1}}, t, [&](std::uint32_t k, double&) {
    called = k == 0;
    return false;
  });
  EXPECT_TRUE(called);
}

}  // namespace
}  // namespace dispatcher::builtin
