// The built-in engine's 8-wide BVH: its float box test never culls what the double slab test
// keeps, the collapsed tree holds every primitive once inside boxes that contain it, and
// traversal of a triangle mesh (compact triangle copy included) finds exactly what brute force
// finds, nearest hits and shadow any-hits alike.
#include "adapters/builtin/geometry/bvh.h"
#include "adapters/builtin/render/world.h"
#include "adapters/builtin/sdl/parser.h"

#include <gtest/gtest.h>

#include <bit>
#include <cfloat>
#include <cmath>
#include <iterator>
#include <random>

namespace dispatcher::builtin {
namespace {

const Geometry kNoGeometry;

// A bumpy height field of cells x cells quads, two triangles each, over [-1, 1]^2.
std::vector<Primitive> height_field(int cells, double bump) {
  auto height = [&](int i, int j) { return bump * std::sin(1.7 * i) * std::cos(2.3 * j); };
  std::vector<Primitive> tris;
  for (int j = 0; j < cells; ++j) {
    for (int i = 0; i < cells; ++i) {
      auto v = [&](int a, int b) {
        return Vec3(2.0 * a / cells - 1, height(a, b), 2.0 * b / cells - 1);
      };
      Primitive t;
      t.type = ShapeType::Triangle;
      t.a = v(i, j);
      t.b = v(i, j + 1);
      t.c = v(i + 1, j);
      tris.push_back(t);
      t.a = v(i + 1, j);
      t.b = v(i, j + 1);
      t.c = v(i + 1, j + 1);
      tris.push_back(t);
    }
  }
  return tris;
}

struct Built {
  BVH bvh;
  std::vector<Primitive> leaf_order;
};

Built build(const std::vector<Primitive>& prims) {
  Built b;
  std::vector<Bounds> bounds;
  for (const Primitive& p : prims) bounds.push_back(primitive_bounds(p, kNoGeometry));
  std::vector<std::uint32_t> order;
  b.bvh.build(bounds, order);
  for (std::uint32_t i : order) b.leaf_order.push_back(prims[i]);
  b.bvh.store_primitives(b.leaf_order);
  return b;
}

// The nearest hit by testing every primitive, and through the BVH.
double brute_force(const std::vector<Primitive>& prims, const Ray& ray) {
  double brute = kInfinity;
  for (const Primitive& p : prims) brute = std::min(brute, intersect(p, kNoGeometry, ray, brute));
  return brute;
}

double nearest(const Built& b, const Ray& ray) {
  double best = kInfinity;
  b.bvh.traverse(ray, best, [&](std::uint32_t k, double& tmax) {
    const double t = b.bvh.intersect(k, b.leaf_order[k], kNoGeometry, ray, 0, tmax);
    if (t < tmax) tmax = t;
    return false;
  });
  return best;
}

WideNode node_with(const Bounds& box) {
  WideNode n;
  for (int a = 0; a < 3; ++a) {
    for (int i = 0; i < WideNode::kWidth; ++i) {
      n.lo[a][i] = INFINITY;
      n.hi[a][i] = -INFINITY;
    }
    // Rounded outwards, as the builder stores a box.
    n.lo[a][0] = round_down(box.lo[a]);
    n.hi[a][0] = round_up(box.hi[a]);
  }
  n.used = 1;
  return n;
}

// round_up is the smallest float at or above x (round_down the largest at or below), also at
// zero, in the subnormals, beyond the float range and for infinities; NaN stays NaN.
TEST(BuiltinBVH, RoundingToFloatIsDirected) {
  auto expect_directed = [](double x) {
    const float up = round_up(x), down = round_down(x);
    if (std::isnan(x)) {
      EXPECT_TRUE(std::isnan(up) && std::isnan(down));
      return;
    }
    EXPECT_GE(static_cast<double>(up), x) << x;
    EXPECT_LE(static_cast<double>(down), x) << x;
    if (std::isinf(x)) return;
    EXPECT_LT(static_cast<double>(std::nextafter(up, -INFINITY)), x) << x;
    EXPECT_GT(static_cast<double>(std::nextafter(down, INFINITY)), x) << x;
  };
  const double special[] = {0.0,     -0.0,     1.0,      -1.0,      1e-300,   -1e-300,
                            1e-45,   -1e-45,   FLT_MIN,  -FLT_MIN,  FLT_MAX,  -FLT_MAX,
                            1e39,    -1e39,    INFINITY, -INFINITY, NAN,      DBL_MAX,
                            DBL_MIN, -DBL_MIN, 0x1p-149, -0x1p-149, 0x1p-150, -0x1p-150};
  for (const double x : special) {
    expect_directed(x);
    expect_directed(std::nextafter(x, INFINITY));
    expect_directed(std::nextafter(x, -INFINITY));
  }
  std::mt19937_64 rng(5);
  for (int i = 0; i < 200000; ++i) {
    const double x = std::ldexp(std::uniform_real_distribution<double>(-1, 1)(rng),
                                std::uniform_int_distribution<int>(-160, 140)(rng));
    expect_directed(x);
    expect_directed(static_cast<float>(x));  // exactly a float: both give it back
    EXPECT_EQ(round_up(static_cast<float>(x)), static_cast<float>(x));
  }
  EXPECT_EQ(round_up(0.0), 0.0f);
  EXPECT_EQ(round_up(1e-300), 0x1p-149f);
  EXPECT_EQ(round_up(-1e39), -FLT_MAX);
  EXPECT_EQ(round_up(1e39), INFINITY);
}

// The box test's per-ray constants, made for all three axes at once, are round_up's and
// round_down's floats and the float of 1 / d, lane by lane, for any origin and direction.
TEST(BuiltinBVH, RayBoxTestRoundsEachAxisAsTheScalarFunctions) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const double special[] = {0.0,   -0.0,    1e-300,   -1e-300,  1e-45,     -1e-45,   1e39,
                            -1e39, FLT_MAX, -FLT_MAX, INFINITY, -INFINITY, 0x1p-149, 1.0 / 3};
  auto lane = [](__m128 v) { return _mm_cvtss_f32(v); };
  auto same = [](float a, float b) {
    return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b);
  };
  for (int i = 0; i < 300000; ++i) {
    Ray r;
    for (int a = 0; a < 3; ++a) {
      const int k = static_cast<int>(rng() % 20);
      r.o[a] =
          k < int(std::size(special)) ? special[k] : u(rng) * std::pow(10.0, int(rng() % 40) - 20);
      r.d[a] = rng() % 9 == 0 ? special[rng() % std::size(special)] : u(rng);
    }
    const RayBoxTest t(r);
    for (int a = 0; a < 3; ++a) {
      const bool negative = std::signbit(static_cast<float>(1 / r.d[a]));
      const float up = round_up(r.o[a]), down = round_down(r.o[a]);
      ASSERT_TRUE(same(lane(t.near_origin[a]), negative ? down : up)) << r.o[a];
      ASSERT_TRUE(same(lane(t.far_origin[a]), negative ? up : down)) << r.o[a];
      ASSERT_TRUE(same(lane(t.inv[a]), static_cast<float>(1 / r.d[a])) ||
                  std::isnan(lane(t.inv[a])))
          << r.d[a];
      ASSERT_EQ(t.near_plane[a], negative ? 1 : 0) << r.d[a];
    }
  }
}

TEST(BuiltinBVH, FloatBoxTestKeepsWhatTheDoubleTestKeeps) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int kept = 0;
  for (int i = 0; i < 200000; ++i) {
    // Small boxes far from the origin and rays that graze them: where float rounding bites.
    const double scale = std::pow(10.0, static_cast<int>(i % 5));
    const Vec3 centre = Vec3(u(rng), u(rng), u(rng)) * scale * 100;
    const Vec3 half =
        Vec3(std::abs(u(rng)), std::abs(u(rng)), std::abs(u(rng))) * (1e-3 * scale) + Vec3(1e-9);
    const Bounds box{centre - half, centre + half};
    Vec3 d = normalize(Vec3(u(rng), u(rng), u(rng)));
    if (i % 7 == 0) d[i % 3] = 0;  // axis-parallel rays: infinite inverse components
    if (!(length(d) > 0)) continue;
    d = normalize(d);
    // Aim at a corner or an edge of the box, from some way off.
    const Vec3 corner(i & 1 ? box.hi.x : box.lo.x, i & 2 ? box.hi.y : box.lo.y,
                      i & 4 ? box.hi.z : box.lo.z);
    const double back = scale * (1 + std::abs(u(rng))) * 10;
    const Ray ray{corner - d * back, d};
    const Vec3 inv(1 / d.x, 1 / d.y, 1 / d.z);
    const double tmax = i % 3 == 0 ? back : kInfinity;  // ending at the corner, or not at all
    if (!hits_bounds(box, ray.o, inv, tmax)) continue;
    ++kept;
    const RayBoxTest test(ray);
    float tnear[WideNode::kWidth];
    const int mask = test.hits(node_with(box), _mm_set1_ps(box_test_limit(tmax)), tnear);
    ASSERT_EQ(mask, 1) << "ray " << i << " grazing a box at scale " << scale
                       << " is culled by the float test";
  }
  EXPECT_GT(kept, 50000);
}

TEST(BuiltinBVH, EveryPrimitiveInExactlyOneLeafInsideItsBoxes) {
  const std::vector<Primitive> tris = height_field(30, 0.2);
  const Built b = build(tris);
  std::vector<int> seen(tris.size(), 0);
  const std::vector<WideNode>& nodes = b.bvh.nodes();
  ASSERT_FALSE(nodes.empty());
  std::vector<std::uint32_t> todo{0};
  while (!todo.empty()) {
    const WideNode& n = nodes[todo.back()];
    todo.pop_back();
    for (int c = 0; c < WideNode::kWidth; ++c) {
      EXPECT_EQ(n.lo[0][c] <= n.hi[0][c], ((n.used >> c) & 1) == 1) << "slot " << c;
      if (!((n.used >> c) & 1)) continue;
      if (n.count[c] == 0) {
        ASSERT_LT(n.child[c], nodes.size());
        todo.push_back(n.child[c]);
        continue;
      }
      for (std::uint32_t k = n.child[c]; k < n.child[c] + n.count[c]; ++k) {
        ASSERT_LT(k, seen.size());
        ++seen[k];
        const Bounds pb = primitive_bounds(b.leaf_order[k], kNoGeometry);
        for (int a = 0; a < 3; ++a) {
          EXPECT_LE(n.lo[a][c], pb.lo[a]);
          EXPECT_GE(n.hi[a][c], pb.hi[a]);
        }
      }
    }
  }
  for (std::size_t k = 0; k < seen.size(); ++k) EXPECT_EQ(seen[k], 1) << "primitive " << k;
  // Up to eight children per node: far fewer nodes than the binary tree's interior nodes
  // (one fewer than its leaves, and leaves hold one to four primitives).
  EXPECT_LT(nodes.size(), tris.size() / 3);
}

TEST(BuiltinBVH, MeshTraversalMatchesBruteForce) {
  const std::vector<Primitive> tris = height_field(40, 0.15);
  const Built b = build(tris);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0;
  for (int i = 0; i < 20000; ++i) {
    // From above, from below and nearly parallel to the surface (deep traversals).
    const Vec3 o(u(rng) * 1.5, i % 3 == 0 ? u(rng) * 0.2 : 1.5 * u(rng), u(rng) * 1.5);
    const Vec3 d = normalize(Vec3(u(rng), (i % 3 == 0 ? 0.05 : 1) * u(rng), u(rng)));
    const Ray ray{o, d};
    const double brute = brute_force(tris, ray), best = nearest(b, ray);
    ASSERT_EQ(best, brute) << "ray " << i;  // the same double test: the very same distance
    if (brute < kInfinity) ++hits;
    // Shadow rays: any hit before `brute` * 1.5 exists exactly when brute found one; the
    // traversal stops at the first.
    const double reach = brute < kInfinity ? brute * 1.5 : 3.0;
    double limit = reach;
    int calls_after_hit = 0;
    bool blocked = false;
    b.bvh.traverse_any(ray, limit, [&](std::uint32_t k, double& tmax) {
      if (blocked) ++calls_after_hit;
      blocked = b.bvh.intersect(k, b.leaf_order[k], kNoGeometry, ray, 0, tmax) < tmax;
      return blocked;
    });
    ASSERT_EQ(blocked, brute < reach) << "ray " << i;
    ASSERT_EQ(calls_after_hit, 0);
  }
  EXPECT_GT(hits, 3000);
  EXPECT_LT(hits, 17000);  // and misses too
}

// Spheres at exponentially growing distances (up to 1e114, far beyond float range) make a
// deep tree with infinite float boxes, and rays start out there too: the float slab test
// turns into infinities and NaNs, and must still find every hit and never walk unused slots.
TEST(BuiltinBVH, DeepTreeMatchesBruteForce) {
  std::vector<Primitive> prims;
  for (int i = 0; i < 3000; ++i) {
    Primitive p;
    p.type = ShapeType::Sphere;
    p.a = Vec3(std::pow(1.3, i % 1000) * (i < 1000 ? 1 : -1), i < 2000 ? 0.0 : 1e-3 * i, 0);
    p.radius = 0.4 * std::pow(1.3, i % 1000) / (1 + i % 7);
    prims.push_back(p);
  }
  const Built b = build(prims);
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0;
  for (int i = 0; i < 3000; ++i) {
    const double reach = std::pow(1.3, 1 + i % 999);
    const Ray ray{{reach * u(rng), reach * u(rng), reach * 0.5 * (1 + std::abs(u(rng)))},
                  normalize(Vec3(0.3 * u(rng), 0.3 * u(rng), -1))};
    const double brute = brute_force(prims, ray), best = nearest(b, ray);
    ASSERT_EQ(best, brute) << "ray " << i;
    hits += brute < kInfinity;
  }
  EXPECT_GT(hits, 100);
}

TEST(BuiltinBVH, CompactTrianglesKeepFlagsAndReportTheirPrimitive) {
  std::vector<Primitive> prims = height_field(4, 0.1);
  prims[3].flags = kNoImage;  // not casting shadows, invisible to the camera
  Primitive s;
  s.type = ShapeType::Sphere;
  s.a = Vec3(0, 2, 0);
  s.radius = 0.5;
  s.flags = kCastsShadow | kNoReflection;
  prims.push_back(s);
  const Built b = build(prims);
  int spheres = 0, hidden = 0;
  for (std::uint32_t k = 0; k < b.leaf_order.size(); ++k) {
    EXPECT_EQ(b.bvh.flags(k), b.leaf_order[k].flags);
    if (b.leaf_order[k].type == ShapeType::Sphere) {
      ++spheres;
      const Ray down{{0, 5, 0}, {0, -1, 0}};
      const Primitive* leaf = nullptr;
      EXPECT_DOUBLE_EQ(b.bvh.intersect(k, b.leaf_order[k], kNoGeometry, down, 0, kInfinity, &leaf),
                       2.5);
      EXPECT_EQ(leaf, &b.leaf_order[k]);
    }
    hidden += b.bvh.flags(k) == kNoImage;
  }
  EXPECT_EQ(spheres, 1);
  EXPECT_EQ(hidden, 1);
}

// A height field of n x n quads as a mesh2 (heights 0.2 sin 5x cos 4z over [-1, 1]^2), with
// `modifiers` in the mesh2; the number of triangles in `count`.
std::string height_field_mesh2(int n, int& count, const std::string& modifiers = "") {
  std::string vertices, faces;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const double x = 2.0 * i / n - 1, z = 2.0 * j / n - 1;
      vertices += (vertices.empty() ? "<" : ",\n<") + std::to_string(x) + ", " +
                  std::to_string(0.2 * std::sin(5 * x) * std::cos(4 * z)) + ", " +
                  std::to_string(z) + ">";
    }
  }
  count = 0;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int v = j * (n + 1) + i;
      faces += (faces.empty() ? "<" : ",\n<") + std::to_string(v) + "," +
               std::to_string(v + n + 1) + "," + std::to_string(v + 1) + ">, ";
      faces += "<" + std::to_string(v + 1) + "," + std::to_string(v + n + 1) + "," +
               std::to_string(v + n + 2) + ">";
      count += 2;
    }
  }
  return "camera { location <0, 2, -3> look_at 0 }\nlight_source { <2, 4, -2> rgb 1 }\n"
         "mesh2 { vertex_vectors { " +
         std::to_string((n + 1) * (n + 1)) + ",\n" + vertices + "} face_indices { " +
         std::to_string(count) + ",\n" + faces + "} pigment { rgb 1 } " + modifiers + " }\n";
}

// The World over a parsed mesh2 of n x n quads: nearest hits and shadows the same as testing
// every triangle, whether the engine's BVH or Embree traces it.
void world_mesh_matches_brute_force(int n) {
  int count = 0;
  const std::string text = height_field_mesh2(n, count);
  Parser parser;
  const Scene scene = parser.parse_string(text, "mesh.pov");
  const World world(scene, 32, 24);
  ASSERT_EQ(world.primitive_count(), static_cast<std::size_t>(count));
  ASSERT_EQ(world.embree_traces_triangles(),
            static_cast<std::size_t>(count) >= EmbreeTriangles::kMinTriangles &&
                EmbreeTriangles::available());
  std::vector<Primitive> tris;
  const MeshData& mesh = *scene.objects.at(0).mesh;
  for (const MeshData::Triangle& t : mesh.triangles) {
    Primitive p;
    p.type = ShapeType::Triangle;
    p.a = mesh.vertices[t.v[0]];
    p.b = mesh.vertices[t.v[1]];
    p.c = mesh.vertices[t.v[2]];
    tris.push_back(p);
  }
  EmbreeTriangles::check_fast_decisions(true);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0, shadowed = 0;
  for (int i = 0; i < 6000; ++i) {
    Ray ray{{u(rng) * 1.2, 1 + u(rng) * 0.5, u(rng) * 1.2 - 1.5},
            normalize(Vec3(u(rng) * 0.5, -0.6 + 0.3 * u(rng), 1))};
    if (i % 2 == 1) {
      // Grazing, 1e-3 to 1 radian below the horizontal, through a point of the surface.
      const double t = brute_force(tris, ray);
      if (t == kInfinity) continue;
      const double phi = 3.2 * u(rng), slope = std::pow(10.0, -1.5 + 1.5 * u(rng));
      const Vec3 d = normalize(Vec3(std::cos(phi), -slope, std::sin(phi)));
      ray = {ray.o + ray.d * t - d * 0.5, d};
    }
    const double brute = brute_force(tris, ray);
    Hit h;
    const bool hit = world.intersect(ray, kInfinity, h);
    ASSERT_EQ(hit, brute < kInfinity) << "ray " << i;
    if (!hit) continue;
    ++hits;
    ASSERT_EQ(h.t, brute) << "ray " << i;
    // A shadow ray from above the hit point (the mesh is a height field) to a light beneath
    // the surface always crosses it.
    const Vec3 above = h.point + Vec3(0, 0.01, 0);
    EXPECT_TRUE(world.visibility(above, Vec3(h.point.x, -5, h.point.z)).is_black()) << "ray " << i;
    const Vec3 light(4, 0.3, 0.2), from = spawn_origin(h, light - h.point);  // a low light
    shadowed += world.visibility(from, light, false, left_behind(h, light - h.point, light - from))
                    .is_black();
  }
  const EmbreeTriangles::FastChecks checks = EmbreeTriangles::fast_checks();
  EmbreeTriangles::check_fast_decisions(false);
  EXPECT_GT(hits, 2000);
  EXPECT_GT(shadowed, 0);  // the bumps shade some of the surface from the low light
  EXPECT_LT(shadowed, hits);
  // Embree's float hits decided no candidate other than the double test would.
  EXPECT_EQ(checks.wrong, 0u);
  if (world.embree_traces_triangles()) {
    EXPECT_GT(checks.fast, 1000u);
  }
}

TEST(BuiltinBVH, WorldMeshMatchesBruteForce) { world_mesh_matches_brute_force(24); }

TEST(BuiltinBVH, EmbreeTracedMeshMatchesBruteForce) {
  ASSERT_TRUE(EmbreeTriangles::available());
  world_mesh_matches_brute_force(48);  // 4608 triangles: Embree traces them
}

// Meshes Embree traces keep their flags: a camera ray passes a no_image mesh (and a shadow
// ray a no_shadow one), and a mesh too small for Embree is passed over alike.
TEST(BuiltinBVH, EmbreeTracedMeshKeepsNoImageAndNoShadow) {
  for (int n : {16, 48}) {
    for (const char* flag : {"no_image", "no_shadow"}) {
      int count = 0;
      Parser parser;
      const Scene scene = parser.parse_string(height_field_mesh2(n, count, flag), "mesh.pov");
      const World world(scene, 32, 24);
      EXPECT_EQ(world.embree_traces_triangles(), n == 48);
      const Ray down{{0.1, 2, 0.2}, {0, -1, 0}};
      Hit h;
      const bool seen = world.intersect(down, 0, kInfinity, h, kNoImage);
      EXPECT_EQ(seen, std::string(flag) != "no_image") << flag << " n " << n;
      EXPECT_TRUE(world.intersect(down, 0, kInfinity, h)) << flag << " n " << n;
      const bool lit = !world.visibility({0.1, 2, 0.2}, {0.1, -2, 0.2}).is_black();
      EXPECT_EQ(lit, std::string(flag) == "no_shadow") << flag << " n " << n;
    }
  }
}

}  // namespace
}  // namespace dispatcher::builtin
