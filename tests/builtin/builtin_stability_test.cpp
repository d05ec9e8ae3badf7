// Numerical stability of the built-in engine at the extremes: spawned rays never re-hit
// their own surface at any scale, closed meshes are watertight, images do not change when a
// scene is scaled or moved far from the origin, grazing rays hit where they should,
// accumulation over millions of samples does not drift, and NaN or infinite samples never
// reach the film. Each test prints the numbers it measured.
#include "adapters/builtin/builtin_engine.h"
#include "adapters/builtin/geometry/shapes.h"
#include "adapters/builtin/render/sampling.h"
#include "adapters/builtin/render/tile_renderer.h"
#include "adapters/builtin/render/world.h"
#include "adapters/builtin/sdl/parser.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

namespace dispatcher::builtin {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon() / 2;

Vec3 uniform_sphere(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const double z = 1 - 2 * u(rng), phi = 2 * std::numbers::pi * u(rng);
  const double r = std::sqrt(std::max(0.0, 1 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

// ---------------------------------------------------------------------------------------
// 1. Spawned rays never re-hit their own surface.

enum class Kind { Sphere, Box, Triangle };

struct Case {
  Primitive shape;
  Geometry geometry;
  Vec3 centre;
  double extent = 1;
  bool closed = true;  // inward rays must reach the far side
};

// A shape of size `scale`, placed at `scale` from the origin; `transformed` puts a rotation
// and a non-uniform scale in between (triangles: applied to the vertices, as meshes are).
Case make_case(Kind kind, bool transformed, double scale) {
  Case c;
  const Transform xf = Transform::translate(Vec3(0.3, -0.6, 0.8) * scale) *
                       Transform::rotate({23, -41, 67}) *
                       Transform::scale(Vec3(1.0, 0.45, 1.7) * scale);
  Primitive& p = c.shape;
  switch (kind) {
    case Kind::Sphere:
      if (transformed) {
        p.type = ShapeType::TransformedSphere;
        p.a = {0.1, -0.2, 0.05};
        p.radius = 0.9;
      } else {
        p.type = ShapeType::Sphere;
        p.a = Vec3(0.3, -0.6, 0.8) * scale;
        p.radius = 0.9 * scale;
      }
      break;
    case Kind::Box:
      if (transformed) {
        p.type = ShapeType::TransformedBox;
        p.a = {-0.5, -0.4, -0.7};
        p.b = {0.6, 0.5, 0.4};
      } else {
        p.type = ShapeType::Box;
        p.a = Vec3(-0.2, -1.1, 0.3) * scale;
        p.b = Vec3(0.9, -0.1, 1.4) * scale;
      }
      break;
    case Kind::Triangle: {
      const Vec3 v[3] = {{-0.7, -0.5, 0.1}, {0.8, -0.3, -0.2}, {0.1, 0.9, 0.3}};
      p.type = ShapeType::Triangle;
      p.a = transformed ? xf.point(v[0]) : v[0] * scale;
      p.b = transformed ? xf.point(v[1]) : v[1] * scale;
      p.c = transformed ? xf.point(v[2]) : v[2] * scale;
      c.closed = false;
      break;
    }
  }
  if (transformed && kind != Kind::Triangle) {
    c.geometry.transforms.push_back(xf);
    p.transform = 0;
  }
  const Bounds b = primitive_bounds(p, c.geometry);
  c.centre = b.centroid();
  c.extent = max_abs(b.hi - b.lo);
  return c;
}

struct ReHits {
  long long rays = 0, outward_hits = 0, inward_misses = 0, inward_self_hits = 0;
  double largest_offset = 0;  // of the spawned origins, relative to the shape's size
};

// `rays` rays spawned from points where random rays from outside met the shape, half of
// them leaving to the outside (they must hit nothing), half going in (closed shapes: they
// must meet the far side, not their own starting point).
ReHits trace_spawned_rays(const Case& c, int rays, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  ReHits r;
  const Geometry& g = c.geometry;
  while (r.rays < rays) {
    const Vec3 o = c.centre + uniform_sphere(rng) * (3 * c.extent);
    const Vec3 target = c.centre + Vec3(u(rng), u(rng), u(rng)) * c.extent;
    const Ray in{o, normalize(target - o)};
    const Primitive* leaf = nullptr;
    const double t = intersect(c.shape, g, in, 0, kInfinity, &leaf);
    if (t == kInfinity) continue;
    const Hit hit = make_hit(*leaf, g, in, t);
    for (int side = 0; side < 2; ++side, ++r.rays) {
      Vec3 w = uniform_sphere(rng);
      if ((dot(w, hit.geometric_normal) > 0) != (side == 0)) w = -w;
      const Ray out{spawn_origin(hit, w), w};
      r.largest_offset = std::max(r.largest_offset, max_abs(out.o - hit.point) / c.extent);
      const double t2 = intersect(c.shape, g, out, 0, kInfinity);
      if (side == 0 || !c.closed) {
        if (t2 < kInfinity) ++r.outward_hits;
      } else if (t2 == kInfinity) {
        ++r.inward_misses;
      } else if (t2 < 1e3 * max_abs(hit.error) / max_abs(w)) {
        ++r.inward_self_hits;
      }
    }
  }
  return r;
}

TEST(BuiltinStability, SpawnedRaysNeverReHitTheirSurfaceAtAnyScale) {
  const char* names[] = {"sphere", "box", "triangle"};
  for (Kind kind : {Kind::Sphere, Kind::Box, Kind::Triangle}) {
    for (bool transformed : {false, true}) {
      long long rays = 0, bad = 0;
      double largest = 0;
      for (int e = -6; e <= 6; ++e) {
        const double scale = std::pow(10.0, e);
        const Case c = make_case(kind, transformed, scale);
        const ReHits r = trace_spawned_rays(c, 100000, 1000 + e);
        EXPECT_EQ(r.outward_hits, 0) << names[int(kind)] << (transformed ? " transformed" : "")
                                     << " at scale 1e" << e << ": rays re-hit the surface";
        EXPECT_EQ(r.inward_misses, 0) << names[int(kind)] << " at scale 1e" << e;
        EXPECT_EQ(r.inward_self_hits, 0) << names[int(kind)] << " at scale 1e" << e;
        // And the offsets stay tiny at every scale: nothing leaks through thin walls.
        EXPECT_LT(r.largest_offset, 1e-13) << names[int(kind)] << " at scale 1e" << e;
        rays += r.rays;
        bad += r.outward_hits + r.inward_misses + r.inward_self_hits;
        largest = std::max(largest, r.largest_offset);
      }
      std::printf(
          "  re-hit %-8s %-11s: %lld rays over scales 1e-6..1e6, %lld re-hits, "
          "largest origin offset %.2g x size\n",
          names[int(kind)], transformed ? "transformed" : "plain", rays, bad, largest);
    }
  }
}

// Rays from around a shape that hit it, each followed by two spawned rays, one to either
// side of its surface: how many spawned rays there were, and how many of them hit the shape
// again at their starting point (within 1000 times the hit's error bound).
std::pair<long long, long long> spawned_self_hits(const Primitive& p, const Geometry& g,
                                                  std::uint64_t seed, int hits_wanted = 10000) {
  const Bounds b = primitive_bounds(p, g);
  const Vec3 centre = b.centroid();
  const double extent = max_abs(b.hi - b.lo);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  long long rays = 0, self_hits = 0;
  for (int hits = 0; hits < hits_wanted;) {
    const Vec3 o = centre + uniform_sphere(rng) * (3 * extent);
    const Ray in{o, normalize(centre + Vec3(u(rng), u(rng), u(rng)) * extent - o)};
    const double t = intersect(p, g, in, 0, kInfinity);
    if (t == kInfinity) continue;
    ++hits;
    const Hit hit = make_hit(p, g, in, t);
    for (int side = 0; side < 2; ++side, ++rays) {
      Vec3 w = uniform_sphere(rng);
      if ((dot(w, hit.geometric_normal) > 0) != (side == 0)) w = -w;
      const double t2 = intersect(p, g, Ray{spawn_origin(hit, w), w}, 0, kInfinity);
      if (t2 < 1e3 * max_abs(hit.error)) ++self_hits;
    }
  }
  return {rays, self_hits};
}

// The transform the curved shapes are placed by at a scale: a rotation and a non-uniform
// scale, moved away from the origin.
Transform placed_at(double scale) {
  return Transform::translate(Vec3(0.3, -0.6, 0.8) * scale) * Transform::rotate({23, -41, 67}) *
         Transform::scale(Vec3(1.0, 0.45, 1.7) * scale);
}

// The other shapes (intersected in their own space, with residual-based bounds), at every
// scale, placed by a transform: a spawned ray's next hit of its own shape, if any (a torus
// is not convex), is never at its starting point.
TEST(BuiltinStability, SpawnedRaysLeaveCurvedSurfacesAtAnyScale) {
  const char* names[] = {"cylinder", "cone", "disc", "torus"};
  const ShapeType types[] = {ShapeType::Cylinder, ShapeType::Cone, ShapeType::Disc,
                             ShapeType::Torus};
  for (int k = 0; k < 4; ++k) {
    long long rays = 0, self_hits = 0;
    for (int e = -6; e <= 6; ++e) {
      const double scale = std::pow(10.0, e);
      Geometry g;
      Primitive p;
      p.type = types[k];
      p.a = types[k] == ShapeType::Disc ? Vec3(0.1, 0.2, 0.3) : Vec3(0, -0.5, 0);
      p.b = types[k] == ShapeType::Disc ? normalize(Vec3(1, 2, 3)) : Vec3(0, 0.7, 0);
      p.radius = types[k] == ShapeType::Torus ? 0.8 : 0.6;
      p.radius2 = types[k] == ShapeType::Torus ? 0.25 : types[k] == ShapeType::Cone ? 0.2 : 0.1;
      g.transforms.push_back(placed_at(scale));
      p.transform = 0;
      const auto [r, bad] = spawned_self_hits(p, g, 77 + e);
      rays += r;
      self_hits += bad;
    }
    std::printf(
        "  re-hit %-8s transformed: %lld rays over scales 1e-6..1e6, %lld hit their "
        "starting point\n",
        names[k], rays, self_hits);
    EXPECT_EQ(self_hits, 0) << names[k];
  }
}

// The same for the swept and revolved solids: a prism of each sweep and a cubic one, lathes
// of each spline type, a sor (POV-Ray's example glass, with a cylindrical foot),
// superellipsoids from box-like to star-like and isosurfaces.
TEST(BuiltinStability, SpawnedRaysLeaveSweptSurfacesAtAnyScale) {
  auto curve = [](SplineType type, std::vector<Point2> p, int step) {
    Curve c;
    for (std::size_t i = 0; i + spline_span(type) <= p.size(); i += step)
      c.add(spline_segment(type, &p[i]));
    return c;
  };
  const std::vector<Point2> star = {{0, 1},    {0.3, 0.3},  {1, 0.2},   {0.4, -0.2},
                                    {0.6, -1}, {0, -0.5},   {-0.6, -1}, {-0.4, -0.2},
                                    {-1, 0.2}, {-0.3, 0.3}, {0, 1}};
  std::vector<Point2> round = {{0.8, 0.8}};
  for (int i = 0; i <= 8; ++i)
    round.push_back({std::cos(i * std::numbers::pi / 4), std::sin(i * std::numbers::pi / 4)});
  round.push_back(round[2]);
  struct Shape {
    const char* name;
    Primitive p;
    Geometry g;
  };
  std::vector<Shape> shapes;
  auto add = [&](const char* name, ShapeType type, Geometry g, double e = 0, double n = 0) {
    Shape s{name, {}, std::move(g)};
    s.p.type = type;
    s.p.radius = e;
    s.p.radius2 = n;
    shapes.push_back(std::move(s));
  };
  for (const bool conic : {false, true}) {
    Geometry g;
    auto prism = std::make_shared<PrismShape>();
    prism->curve = curve(SplineType::Linear, star, 1);
    prism->height1 = conic ? 0.2 : -0.5;
    prism->height2 = conic ? 1 : 0.5;
    prism->conic = conic;
    g.prisms.push_back(prism);
    add(conic ? "prism (conic)" : "prism", ShapeType::Prism, g);
  }
  {
    Geometry g;
    auto prism = std::make_shared<PrismShape>();
    prism->curve = curve(SplineType::Cubic, round, 1);
    prism->height2 = 0.3;
    g.prisms.push_back(prism);
    add("prism (cubic)", ShapeType::Prism, g);
  }
  const std::vector<Point2> profile = {{0, 0},   {0.5, 0.1}, {0.6, 0.4}, {0.3, 0.6},
                                       {0.4, 1}, {0.2, 1.1}, {0, 1.2},   {0.1, 1.3}};
  const SplineType splines[] = {SplineType::Linear, SplineType::Quadratic, SplineType::Cubic,
                                SplineType::Bezier};
  const char* lathe_names[] = {"lathe (linear)", "lathe (quadratic)", "lathe (cubic)",
                               "lathe (bezier)"};
  for (int k = 0; k < 4; ++k) {
    Geometry g;
    auto lathe = std::make_shared<LatheShape>();
    lathe->curve = curve(splines[k], profile, splines[k] == SplineType::Bezier ? 4 : 1);
    g.lathes.push_back(lathe);
    add(lathe_names[k], ShapeType::Lathe, g);
  }
  {
    Geometry g;
    g.sors.push_back(std::make_shared<SorShape>(SorShape::from_points({{0.150754, 0},
                                                                       {0.150754, 0},
                                                                       {0.150754, 0.155779},
                                                                       {0.150754, 0.39196},
                                                                       {0.140704, 0.449749},
                                                                       {0.082915, 0.48995},
                                                                       {0.125628, 0.530151},
                                                                       {0.140704, 0.582915},
                                                                       {0.047739, 0.919598},
                                                                       {0.047739, 1},
                                                                       {0, 1.035176}},
                                                                      false)));
    add("sor", ShapeType::Sor, g);
  }
  add("superellipsoid <0.1, 0.1>", ShapeType::Superellipsoid, {}, 0.1, 0.1);
  add("superellipsoid <1, 0.5>", ShapeType::Superellipsoid, {}, 1, 0.5);
  add("superellipsoid <2.5, 3>", ShapeType::Superellipsoid, {}, 2.5, 3);
  // Isosurfaces: a torus, a rounded box, and a sphere that its box container cuts into a
  // cube (whose faces are the container's).
  const std::pair<const char*, const char*> isosurfaces[] = {
      {"isosurface (f_torus)", "f_torus(x, y, z, 0.6, 0.3)"},
      {"isosurface (f_rounded_box)", "f_rounded_box(x, y, z, 0.2, 0.8, 0.8, 0.8)"},
      {"isosurface (container)", "sqrt(x*x + y*y + z*z) - 1.3"}};
  for (const auto& [name, f] : isosurfaces) {
    Parser parser;
    const Scene scene =
        parser.parse_string(std::string("#include \"functions.inc\"\nisosurface { function { ") +
                                f + " } all_intersections }",
                            "iso.pov");
    Geometry g;
    g.isosurfaces.push_back(scene.objects[0].isosurface);
    add(name, ShapeType::Isosurface, g);
  }
  // Julia fractals: a quaternion one and a hypercomplex one.
  const std::pair<const char*, const char*> fractals[] = {
      {"julia_fractal (quaternion)", "<-0.083, 0.0, -0.83, -0.025> quaternion sqr max_iteration 8"},
      {"julia_fractal (hypercomplex)", "<-0.745, 0, 0.113, 0.05> hypercomplex max_iteration 9"}};
  for (const auto& [name, items] : fractals) {
    Parser parser;
    const Scene scene =
        parser.parse_string(std::string("julia_fractal { ") + items + " }", "julia.pov");
    Geometry g;
    g.julia_fractals.push_back(scene.objects[0].julia_fractal);
    add(name, ShapeType::JuliaFractal, g);
  }
  for (Shape& s : shapes) {
    long long rays = 0, self_hits = 0;
    for (int e = -6; e <= 6; e += 2) {
      Geometry g = s.g;
      g.transforms.push_back(placed_at(std::pow(10.0, e)));
      s.p.transform = 0;
      const auto [r, bad] = spawned_self_hits(s.p, g, 91 + e, 2000);
      rays += r;
      self_hits += bad;
    }
    std::printf(
        "  re-hit %-26s: %lld rays over scales 1e-6..1e6, %lld hit their starting "
        "point\n",
        s.name, rays, self_hits);
    EXPECT_EQ(self_hits, 0) << s.name;
  }
}

// ---------------------------------------------------------------------------------------
// 2. Watertight meshes: rays from inside a closed mesh never escape.

// An icosphere (the icosahedron with every face cut into four, `levels` times) of radius 1 as
// a mesh2 with shared vertices; `vertices` receives them.
std::string icosphere_mesh2(int levels, std::vector<Vec3>& vertices,
                            std::vector<std::array<int, 3>>& faces) {
  const double phi = (1 + std::sqrt(5.0)) / 2;
  vertices = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
              {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
              {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
  for (Vec3& v : vertices) v = normalize(v);
  faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
           {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
           {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> middle;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = middle.find(key);
      if (it != middle.end()) return it->second;
      vertices.push_back(normalize(vertices[a] + vertices[b]));
      return middle[key] = static_cast<int>(vertices.size() - 1);
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& f : faces) {
      const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
      next.push_back({f[0], ab, ca});
      next.push_back({f[1], bc, ab});
      next.push_back({f[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    faces = std::move(next);
  }
  std::ostringstream s;
  s.precision(17);
  s << "mesh2 {\n vertex_vectors { " << vertices.size();
  for (const Vec3& v : vertices) s << ", <" << v.x << ", " << v.y << ", " << v.z << ">";
  s << " }\n face_indices { " << faces.size();
  for (const auto& f : faces) s << ", <" << f[0] << ", " << f[1] << ", " << f[2] << ">";
  s << " }\n pigment { rgb 1 }\n}\n";
  return s.str();
}

// Through Embree (embree_triangles.h) as through the engine's own BVH.
class ClosedMesh : public testing::TestWithParam<MeshTracing> {};

TEST_P(ClosedMesh, RaysFromInsideNeverEscape) {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> faces;
  const std::string mesh = icosphere_mesh2(5, vertices, faces);
  Parser parser;
  const Scene scene =
      parser.parse_string("camera { location <0, 0, -5> look_at 0 }\n" + mesh, "icosphere.pov");
  const World world(scene, 8, 8, GetParam());
  ASSERT_EQ(world.primitive_count(), faces.size());
  ASSERT_EQ(world.embree_traces_triangles(), GetParam() == MeshTracing::Auto);

  // Every decision the Embree filter takes from Embree's float hit alone is checked against
  // the double test.
  EmbreeTriangles::check_fast_decisions(true);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  const int rays = 1000000;
  int escapes = 0, off_surface = 0;
  for (int i = 0; i < rays; ++i) {
    // From a random point inside, towards a vertex, a point on an edge, or anywhere: the
    // first two are where a non-watertight test lets rays through.
    const Vec3 o = uniform_sphere(rng) * (0.95 * std::cbrt(u(rng)));
    const auto& f = faces[std::min(faces.size() - 1, std::size_t(u(rng) * faces.size()))];
    Vec3 target;
    switch (i % 3) {
      case 0:
        target = vertices[f[i / 3 % 3]];
        break;
      case 1: {
        const double s = u(rng);
        target = vertices[f[0]] * s + vertices[f[1]] * (1 - s);
        break;
      }
      default:
        target = o + uniform_sphere(rng);
        break;
    }
    const Ray ray{o, normalize(target - o)};
    Hit hit;
    if (!world.intersect(ray, 0, kInfinity, hit)) {
      ++escapes;
      continue;
    }
    const double r = length(hit.point);
    if (r > 1 + 1e-12 || r < 0.999) ++off_surface;  // an inscribed facet is within 0.1 %
  }
  const EmbreeTriangles::FastChecks checks = EmbreeTriangles::fast_checks();
  EmbreeTriangles::check_fast_decisions(false);
  std::printf(
      "  watertight (%s): %d rays from inside a %zu-triangle icosphere (1/3 through "
      "vertices, 1/3 through edges): %d escaped, %d hit off the surface; %llu candidates "
      "decided from Embree's hit alone, %llu of them wrongly\n",
      world.embree_traces_triangles() ? "Embree" : "own BVH", rays, faces.size(), escapes,
      off_surface, static_cast<unsigned long long>(checks.fast),
      static_cast<unsigned long long>(checks.wrong));
  EXPECT_EQ(escapes, 0);
  EXPECT_EQ(off_surface, 0);
  EXPECT_EQ(checks.wrong, 0u);
  // The rays through vertices and edges are decided by the double test.
  if (world.embree_traces_triangles()) {
    EXPECT_GT(checks.fast, rays / 4u);
  }
}

// Rays spawned where rays from outside met a closed mesh, at every scale and far from the
// origin: those leaving outwards hit nothing (the icosphere is convex), those going in meet
// the far side, never their starting point.
TEST_P(ClosedMesh, SpawnedRaysLeaveItAtAnyScale) {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> faces;
  std::string mesh = icosphere_mesh2(4, vertices, faces);  // 5120 triangles
  mesh.resize(mesh.rfind('}'));                            // room for a transform
  for (int e = -6; e <= 6; e += 3) {
    for (double away : {0.0, 10.0, 1e3}) {
      const double scale = std::pow(10.0, e);
      const Vec3 centre = Vec3(0.3, -0.6, 0.8) * (away * scale);
      std::ostringstream text;
      text.precision(17);
      text << "camera { location <0, 0, -5> look_at 0 }\n"
           << mesh << " scale " << scale << " translate <" << centre.x << ", " << centre.y << ", "
           << centre.z << "> }\n";
      Parser parser;
      const World world(parser.parse_string(text.str(), "icosphere.pov"), 8, 8, GetParam());
      // Triangles 1000 of their sphere's sizes from the origin are not held well by floats:
      // the engine's BVH keeps them.
      ASSERT_EQ(world.embree_traces_triangles(), GetParam() == MeshTracing::Auto && away < 1e3);
      std::mt19937_64 rng(77 + e);
      std::uniform_real_distribution<double> u(-0.5, 0.5);
      long long spawned = 0, outward_hits = 0, inward_misses = 0, self_hits = 0;
      EmbreeTriangles::check_fast_decisions(true);
      while (spawned < 40000) {
        const Vec3 o = centre + uniform_sphere(rng) * (3 * scale);
        const Vec3 target = centre + Vec3(u(rng), u(rng), u(rng)) * scale;
        Hit hit;
        if (!world.intersect(Ray{o, normalize(target - o)}, 0, kInfinity, hit)) continue;
        for (int side = 0; side < 2; ++side, ++spawned) {
          Vec3 w = uniform_sphere(rng);
          if ((dot(w, hit.geometric_normal) > 0) != (side == 0)) w = -w;
          Hit next;
          // As the renderer spawns them: the triangle left behind is passed over untested
          // (checked against the double test, below).
          const bool again = world.intersect(spawn_ray(hit, w, w), 0, kInfinity, next);
          if (side == 0) {
            outward_hits += again;
          } else if (!again) {
            ++inward_misses;
          } else if (next.t < 1e3 * max_abs(hit.error)) {
            ++self_hits;
          }
        }
      }
      const EmbreeTriangles::FastChecks checks = EmbreeTriangles::fast_checks();
      EmbreeTriangles::check_fast_decisions(false);
      std::printf(
          "  spawned (%s) scale 1e%d, %g sizes away: %lld rays, %lld re-hits, %lld escapes; "
          "%llu decided from Embree's hit alone, %llu wrongly\n",
          world.embree_traces_triangles() ? "Embree" : "own BVH", e, away, spawned,
          outward_hits + self_hits, inward_misses, static_cast<unsigned long long>(checks.fast),
          static_cast<unsigned long long>(checks.wrong));
      EXPECT_EQ(checks.wrong, 0u) << "scale 1e" << e << ", " << away << " sizes away";
      if (world.embree_traces_triangles()) {
        EXPECT_GT(checks.fast, 0u);
      }
      EXPECT_EQ(outward_hits, 0) << "scale 1e" << e << ", " << away << " sizes away";
      EXPECT_EQ(inward_misses, 0) << "scale 1e" << e << ", " << away << " sizes away";
      EXPECT_EQ(self_hits, 0) << "scale 1e" << e << ", " << away << " sizes away";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(BuiltinStability, ClosedMesh,
                         testing::Values(MeshTracing::Auto, MeshTracing::OwnBvh),
                         [](const auto& info) {
                           return info.param == MeshTracing::Auto ? "Embree" : "OwnBvh";
                         });

// ---------------------------------------------------------------------------------------
// 3. Scale invariance: the same scene scaled and moved renders the same image.

// One directory per process (test processes running side by side write scenes of one name),
// removed when the process ends.
struct SceneDir {
  std::filesystem::path path = std::filesystem::temp_directory_path() /
                               ("builtin_stability_test_" + std::to_string(getpid()));
  ~SceneDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

std::filesystem::path write_scene(const std::string& name, const std::string& text) {
  static const SceneDir scenes;
  const auto& dir = scenes.path;
  std::filesystem::create_directories(dir);
  const auto p = dir / name;
  std::ofstream(p) << text;
  return p;
}

EngineJob job_for(const std::filesystem::path& scene, int w, int h, int spp, std::uint64_t seed,
                  int max_depth = 4, const char* model = "path") {
  EngineJob job;
  job.scene = scene;
  job.width = w;
  job.height = h;
  job.spp = spp;
  job.seed = seed;
  job.threads = 1;
  job.options.values["max_depth"] = static_cast<long long>(max_depth);
  job.options.values["model"] = std::string(model);
  return job;
}

Bucket whole(int w, int h, int s0, int s1) {
  Bucket b;
  b.rect = {0, 0, w, h};
  b.sample_begin = s0;
  b.sample_end = s1;
  return b;
}

// A small scene of every kind of shape, with everything in it (camera and light included)
// scaled by `scale` and then moved by `offset`.
std::string scaled_scene(const std::string& scale, const std::string& offset) {
  // The camera takes no scale: its points are scaled in place.
  const std::string xf = " scale S translate T ";
  return "#version 3.7;\n"
         "global_settings { assumed_gamma 1 }\n"
         "#declare S = " +
         scale + ";\n#declare T = " + offset +
         ";\n"
         "camera { location <0, 1.6, -4> * S + T look_at <0, 0.6, 0> * S + T angle 50 }\n"
         "light_source { <-3, 5, -4>, rgb 1" +
         xf +
         "}\n"
         "background { rgb <0.3, 0.4, 0.5> }\n"
         "union {\n"
         "  plane { y, 0 pigment { rgb 0.7 } finish { ambient 0 diffuse 1 } }\n"
         "  sphere { <-0.9, 0.6, 0>, 0.6 pigment { rgb <0.9, 0.3, 0.2> } finish { ambient 0 } }\n"
         "  box { <-0.4, 0, -0.4>, <0.4, 0.8, 0.4> rotate y*30 translate <0.9, 0, 0.3>\n"
         "        pigment { rgb <0.2, 0.5, 0.9> } finish { ambient 0 } }\n"
         "  sphere { 0, 0.3 scale <2, 1, 1> translate <0.2, 0.3, -1.2> pigment { rgb 0.9 }\n"
         "           finish { ambient 0 reflection 0.5 } }\n"
         "  triangle { <-2, 0, 2>, <2, 0, 2.5>, <0, 2, 2> pigment { rgb <0.8, 0.8, 0.2> }\n"
         "             finish { ambient 0 } }\n"
         "  cylinder { <1.8, 0, -0.6>, <1.8, 1, -0.6>, 0.25 pigment { rgb 0.6 } finish { ambient 0 "
         "} }\n"
         "  torus { 0.4, 0.1 translate <-1.8, 0.1, -0.8> pigment { rgb 0.5 } finish { ambient 0 } "
         "}\n"
         "  disc { <0, 1.5, 1.2>, <0, 0, -1>, 0.3 pigment { rgb 1 } finish { ambient 0 } }\n" +
         xf + "}\n";
}

std::vector<float> render_scene(const std::string& name, const std::string& text,
                                std::uint64_t seed, int w, int h, int spp,
                                const char* model = "path") {
  BuiltinEngine e;
  e.prepare(job_for(write_scene(name, text), w, h, spp, seed, 4, model));
  return e.render(whole(w, h, 0, spp)).pixels;
}

double mean_abs_difference(const std::vector<float>& a, const std::vector<float>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += std::abs(double(a[i]) - b[i]);
  return s / a.size();
}

TEST(BuiltinStability, ScaledAndMovedScenesRenderTheSameImage) {
  const int w = 40, h = 30, spp = 8;
  const std::vector<float> base = render_scene("unit.pov", scaled_scene("1", "0"), 1, w, h, spp);
  // The noise: the same scene with other random numbers.
  const std::vector<float> reseeded =
      render_scene("unit.pov", scaled_scene("1", "0"), 2, w, h, spp);
  const double noise = mean_abs_difference(base, reseeded);
  double mean = 0;
  for (float v : base) mean += v;
  mean /= base.size();
  ASSERT_GT(mean, 0.05);
  std::printf("  scale invariance: mean pixel %.4f, noise (another seed) %.5f\n", mean, noise);
  const struct {
    const char* scale;
    const char* offset;
  } cases[] = {{"1e-4", "0"}, {"1e5", "0"}, {"1", "<1e5, 1e5, 1e5>"}, {"1e-4", "<1e5, 0, 0>"}};
  for (const auto& c : cases) {
    const std::vector<float> img =
        render_scene("scaled.pov", scaled_scene(c.scale, c.offset), 1, w, h, spp);
    ASSERT_EQ(img.size(), base.size());
    const double diff = mean_abs_difference(img, base);
    int changed = 0;
    for (std::size_t i = 0; i < img.size(); ++i)
      changed += std::abs(double(img[i]) - base[i]) > 1e-3;
    std::printf(
        "  scale %-5s translate %-16s: mean |difference| %.3g (%.2g of the noise), "
        "%d of %zu values differ by more than 1e-3\n",
        c.scale, c.offset, diff, diff / noise, changed, img.size());
    EXPECT_LT(diff, 0.25 * noise) << "scale " << c.scale << " translate " << c.offset;
  }
}

// The classic model, one ray through each pixel centre (as `povray -A`): POV-Ray's fixed
// tolerances would lose every shadow at 1e-4; scaled to the scene's size they do not.
TEST(BuiltinStability, ClassicModelRendersScaledAndMovedScenesTheSame) {
  const int w = 80, h = 60;
  const std::vector<float> base =
      render_scene("unit.pov", scaled_scene("1", "0"), 1, w, h, 1, "classic");
  const struct {
    const char* scale;
    const char* offset;
  } cases[] = {{"1e-4", "0"}, {"1e5", "0"}, {"1", "<1e5, 1e5, 1e5>"}, {"1e-4", "<1e5, 0, 0>"}};
  for (const auto& c : cases) {
    const std::vector<float> img =
        render_scene("scaled.pov", scaled_scene(c.scale, c.offset), 1, w, h, 1, "classic");
    ASSERT_EQ(img.size(), base.size());
    double se = 0;
    for (std::size_t i = 0; i < img.size(); ++i)
      se += (double(img[i]) - base[i]) * (double(img[i]) - base[i]);
    const double rmse = std::sqrt(se / img.size());
    std::printf("  classic, scale %-5s translate %-16s: RMSE %.5f against scale 1\n", c.scale,
                c.offset, rmse);
    EXPECT_LE(rmse, 0.002) << "scale " << c.scale << " translate " << c.offset;
  }
}

// ---------------------------------------------------------------------------------------
// 4. Grazing rays on planes and spheres.

// Largest coordinate difference between p and the exact point of the ray at t.
double point_error(const Ray& ray, long double t, Vec3 p) {
  double worst = 0;
  for (int k = 0; k < 3; ++k)
    worst =
        std::max(worst, double(std::abs((long double)ray.o[k] + (long double)ray.d[k] * t - p[k])));
  return worst;
}

TEST(BuiltinStability, GrazingRaysHitWhereTheyShould) {
  Parser parser;
  const Scene scene = parser.parse_string(
      "camera { location <0, 0, -5> look_at 0 }\n"
      "plane { <0.3, 1, -0.2>, 0.7 }\n"
      "sphere { <2, 30, -1>, 3 }\n"
      // A flat quad in y = 20 (its BVH node has no thickness).
      "mesh { triangle { <-1e4, 20, -1e4>, <1e4, 20, -1e4>, <1e4, 20, 1e4> }\n"
      "       triangle { <-1e4, 20, -1e4>, <1e4, 20, 1e4>, <-1e4, 20, 1e4> } }\n",
      "grazing.pov");
  const World world(scene, 8, 8);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0, 1);
  const Vec3 pn = normalize(Vec3(0.3, 1, -0.2));
  double pd = 0;  // the plane's distance from the origin, as World placed it
  {
    Hit h;
    ASSERT_TRUE(world.intersect(Ray{{0, -100, 0}, {0, 1, 0}}, 0, kInfinity, h));
    pd = dot(pn, h.point);
  }
  for (int e = 1; e <= 6; ++e) {
    const double angle = std::pow(10.0, -e);
    double worst_plane = 0, worst_sphere = 0, worst_quad = 0;
    int misses = 0, outside_bound = 0;
    for (int i = 0; i < 2000; ++i) {
      // A tangent direction of the surface, tilted by `angle` into it.
      auto tangent = [&](Vec3 n) {
        Vec3 t = cross(n, uniform_sphere(rng));
        return normalize(t);
      };
      {  // Plane: from a point at height h above it.
        const Vec3 foot = Vec3(u(rng) - 0.5, 0, u(rng) - 0.5) * 10;
        const Vec3 on = foot - pn * (dot(pn, foot) - pd);  // on the plane
        const Vec3 d = normalize(tangent(pn) * std::cos(angle) - pn * std::sin(angle));
        const double L = 1 + 9 * u(rng);
        const Ray ray{on - d * L, d};
        Hit hit;
        if (!world.intersect(ray, 0, 1e3, hit) || !std::isfinite(hit.t)) {
          ++misses;
          continue;
        }
        // Reference: the same ray and plane in long double.
        long double nd = 0, no = 0;
        for (int k = 0; k < 3; ++k) {
          nd += (long double)pn[k] * ray.d[k];
          no += (long double)pn[k] * ray.o[k];
        }
        const long double tref = ((long double)pd - no) / nd;
        // t = (distance - n.o) / n.d: the numerator's rounding, over the small n.d.
        const double scale = (std::abs(pd) + dot(vabs(pn), vabs(ray.o))) / std::abs(dot(pn, ray.d));
        worst_plane = std::max({worst_plane, double(std::abs(hit.t - tref) / scale) / kEps,
                                point_error(ray, tref, hit.point) / scale / kEps});
        long double residual = -(long double)pd;
        for (int k = 0; k < 3; ++k) residual += (long double)pn[k] * hit.point[k];
        if (std::abs(residual) > dot(vabs(pn), hit.error)) ++outside_bound;
      }
      {  // Sphere: entering at a known point p at `angle` to its tangent plane.
        const Vec3 c{2, 30, -1};
        const double r = 3;
        const Vec3 n = uniform_sphere(rng);
        const Vec3 p = c + n * r;
        const Vec3 d = normalize(tangent(n) * std::cos(angle) - n * std::sin(angle));
        const Ray ray{p - d * (0.5 * r), d};
        Hit hit;
        if (!world.intersect(ray, 0, kInfinity, hit) || !std::isfinite(hit.t)) {
          ++misses;
          continue;
        }
        // Reference root in long double for the ray as it is represented.
        long double f[3], fd = 0, ff = 0;
        for (int k = 0; k < 3; ++k) {
          f[k] = (long double)ray.o[k] - c[k];
          fd += f[k] * ray.d[k];
          ff += f[k] * f[k];
        }
        const long double tc = -fd, l2 = ff - fd * fd;
        const long double tref = tc - std::sqrt((long double)r * r - l2);
        // Rounding moves a grazing hit along the ray by about eps / angle of the radius.
        worst_sphere = std::max({worst_sphere, double(std::abs(hit.t - tref) / (r / angle)) / kEps,
                                 point_error(ray, tref, hit.point) / (r / angle) / kEps});
        long double dist2 = 0;
        for (int k = 0; k < 3; ++k) dist2 += std::pow((long double)hit.point[k] - c[k], 2);
        if (std::abs(std::sqrt(dist2) - r) > dot(vabs(hit.normal), hit.error)) ++outside_bound;
      }
      {  // The flat quad through the BVH: must never be skipped.
        const Vec3 up{0, 1, 0};
        const Vec3 p{u(rng) * 40 - 20, 20, u(rng) * 40 - 20};  // where the plane is below
        const Vec3 d = normalize(tangent(up) * std::cos(angle) - up * std::sin(angle));
        const double L = 1 + 9 * u(rng);
        const Ray ray{p - d * L, d};
        Hit hit;
        if (!world.intersect(ray, 0, 1e3, hit) || hit.primitive->type != ShapeType::Triangle) {
          ++misses;
          continue;
        }
        const long double tref = (20.0L - ray.o.y) / ray.d.y;
        // The triangle test's t is good to a few eps of the distances to the vertices.
        worst_quad = std::max(worst_quad, double(std::abs(hit.t - tref) / 2e4) / kEps);
      }
    }
    std::printf(
        "  grazing %.0e rad: t and point errors: plane <= %.1f eps (|n.o|+|dist|)/|n.d|, sphere <= "
        "%.2f eps r/angle, "
        "flat mesh <= %.1f eps size; %d misses, %d points outside their error bound\n",
        angle, worst_plane, worst_sphere, worst_quad, misses, outside_bound);
    EXPECT_EQ(misses, 0) << angle;
    EXPECT_EQ(outside_bound, 0) << angle;
    EXPECT_LT(worst_plane, 8) << angle;
    EXPECT_LT(worst_sphere, 16) << angle;
    EXPECT_LT(worst_quad, 8) << angle;
  }
}

// ---------------------------------------------------------------------------------------
// 5. Accumulation over 10^6 samples.

TEST(BuiltinStability, MillionSamplesOfAConstantAreExactlyThatConstant) {
  Bucket b = whole(1, 1, 0, 1000000);
  for (double c : {0.1, 1.0 / 3, 7.77e-5, 123.456}) {
    const Tile t = render_tile(b, 1, [c](int, int, int) { return Color(c, 2 * c, c / 7); });
    // What a plain double sum would have given, for comparison.
    double naive = 0;
    for (int s = 0; s < b.sample_end; ++s) naive += c;
    std::printf(
        "  constant %.6g over 1e6 samples: pixel %.9g (float of it %.9g), plain double "
        "sum off by %.2g relative\n",
        c, t.pixels[0], double(float(c)), std::abs(naive / b.sample_end - c) / c);
    EXPECT_EQ(t.pixels[0], static_cast<float>(c));
    EXPECT_EQ(t.pixels[1], static_cast<float>(2 * c));
    EXPECT_EQ(t.pixels[2], static_cast<float>(c / 7));
    EXPECT_EQ(t.bad_samples, 0);
  }
}

TEST(BuiltinStability, MillionSamplesOfAKnownIntegralConverge) {
  // (a) The accumulator alone: u^2 over the engine's own random numbers integrates to 1/3.
  const double sigma_u2 = std::sqrt(1.0 / 5 - 1.0 / 9);
  for (int n : {10000, 100000, 1000000}) {
    const Tile t = render_tile(whole(1, 1, 0, n), 1, [](int x, int y, int s) {
      const double v = sample_uniform(x, y, s, 7, 3);
      return Color(v * v);
    });
    const double err = std::abs(t.pixels[0] - 1.0 / 3);
    std::printf("  integral of u^2 with %7d samples: %.7f, error %.2g (%.2f sigma)\n", n,
                t.pixels[0], err, err / (sigma_u2 / std::sqrt(n)));
    EXPECT_LT(err, 4 * sigma_u2 / std::sqrt(n)) << n;
  }
  // (b) Through the engine: a white-sky gradient L(d) = d.y over a Lambertian floor of albedo
  // 0.5 (no lights, nothing else). The floor reflects albedo * integral of L cos / pi over the
  // hemisphere = 0.5 * 2/3.
  const auto scene =
      write_scene("sky.pov",
                  "#version 3.7;\n"
                  "global_settings { assumed_gamma 1 }\n"
                  "camera { location <0, 1, -1> look_at 0 angle 10 }\n"
                  "sky_sphere { pigment { gradient y color_map { [0 rgb 0] [1 rgb 1] } } }\n"
                  "plane { y, 0 pigment { rgb 0.5 } finish { ambient 0 diffuse 1 } }\n");
  const double expected = 0.5 * 2.0 / 3;
  // Each sample is 0.5 * cos(theta) under cosine sampling: sigma = 0.5 * sqrt(1/2 - 4/9).
  const double sigma = 0.5 * std::sqrt(1.0 / 2 - 4.0 / 9);
  BuiltinEngine e;
  e.prepare(job_for(scene, 1, 1, 1000000, 11, 2));
  double last_error = 1;
  for (int n : {10000, 100000, 1000000}) {
    const Tile t = e.render(whole(1, 1, 0, n));
    const double err = std::abs(t.pixels[0] - expected);
    std::printf(
        "  sky over a diffuse floor, %7d samples: %.7f (analytic %.7f), error %.2g "
        "(%.2f sigma)\n",
        n, t.pixels[0], expected, err, err / (sigma / std::sqrt(n)));
    EXPECT_LT(err, 4 * sigma / std::sqrt(n)) << n;
    EXPECT_EQ(t.bad_samples, 0);
    last_error = err;
  }
  EXPECT_LT(last_error, 1e-3);
}

// ---------------------------------------------------------------------------------------
// 6. NaN and infinite samples never reach the film.

TEST(BuiltinStability, NaNAndInfiniteSamplesAreCountedAndDropped) {
  const double inf = std::numeric_limits<double>::infinity();
  // Every fifth sample of every pixel is NaN or infinite in one channel.
  const Tile t = render_tile(whole(4, 3, 0, 1000), 2, [inf](int x, int, int s) {
    if (s % 5 == 0) return s % 10 == 0 ? Color(0.5, std::nan(""), 0.5) : Color(-inf, 0.5, 0.5);
    return Color(0.5, 0.5, x == 3 && s == 1 ? inf : 0.5);
  });
  EXPECT_EQ(t.bad_samples, 12 * 200 + 3);
  for (std::size_t i = 0; i < t.pixels.size(); ++i) {
    ASSERT_TRUE(std::isfinite(t.pixels[i]));
    const bool last_column = i / 3 % 4 == 3;  // one more sample dropped there
    EXPECT_FLOAT_EQ(t.pixels[i], last_column ? 0.5f * 799 / 1000 : 0.5f * 800 / 1000) << i;
  }
  // Finite samples whose mean does not fit a float: written black, counted once.
  const Tile big =
      render_tile(whole(1, 1, 0, 4), 1, [](int, int, int) { return Color(1e300, 1, 1); });
  EXPECT_EQ(big.pixels[0], 0.0f);
  EXPECT_EQ(big.bad_samples, 1);
}

TEST(BuiltinStability, OverflowingLightsGiveAFiniteImageAndACount) {
  // Four lights of rgb 1e308 on a white floor: each light alone is finite, their sum is not.
  const auto scene =
      write_scene("overflow.pov",
                  "#version 3.7;\n"
                  "global_settings { assumed_gamma 1 }\n"
                  "camera { location <0, 1, -2> look_at 0 }\n"
                  "light_source { <0, 10, 0>, rgb 1e308 }\n"
                  "light_source { <1, 10, 0>, rgb 1e308 }\n"
                  "light_source { <0, 10, 1>, rgb 1e308 }\n"
                  "light_source { <-1, 10, 0>, rgb 1e308 }\n"
                  "background { rgb 0.25 }\n"
                  "plane { y, 0 pigment { rgb 1 } finish { ambient 0 diffuse 1 } }\n");
  const int w = 8, h = 8, spp = 4;
  BuiltinEngine e;
  e.prepare(job_for(scene, w, h, spp, 1));
  const Tile t = e.render(whole(w, h, 0, spp));
  long long black = 0;
  for (float v : t.pixels) {
    ASSERT_TRUE(std::isfinite(v));
    black += v == 0;
  }
  std::printf(
      "  overflowing lights: %lld bad samples of %d (one more per pixel whose finite "
      "samples overflow the mean), %lld of %zu values black, none above the sky's\n",
      t.bad_samples, w * h * spp, black, t.pixels.size());
  // The floor fills the lower part of the view and every sample that sees it overflows.
  EXPECT_GT(t.bad_samples, w * h * spp / 4);
  EXPECT_GT(black, 0);
  // What is left is the sky's share of a pixel: never more than the sky itself.
  for (float v : t.pixels) EXPECT_TRUE(v >= 0 && v <= 0.25f + 1e-6) << v;
}

}  // namespace
}  // namespace dispatcher::builtin
