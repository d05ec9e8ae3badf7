// The built-in engine's blob and height_field: a blob of one component against the sphere it
// is, fields of several components (negative ones too), cylinders, transforms, CSG; a height
// field from synthetic PNG images against brute-force triangles, its watertightness, POV-Ray's
// rules for reading heights, its water level; polygons with holes; and the refusals.
#include "adapters/builtin/geometry/shapes.h"
#include "adapters/builtin/render/height_image.h"
#include "adapters/builtin/render/world.h"
#include "adapters/builtin/sdl/parser.h"
#include "dispatcher/core/image_read.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <png.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

namespace dispatcher::builtin {
namespace {

namespace fs = std::filesystem;

World world_of(const std::string& text, const fs::path& dir = ".") {
  Parser parser;
  return World(
      parser.parse_string("camera { location <0, 0, -10> look_at 0 }\n" + text, "t.pov", dir), 32,
      24);
}

double hit_t(const World& w, Ray r, Vec3* normal = nullptr) {
  Hit h;
  if (!w.intersect(r, 0, kInfinity, h)) return kInfinity;
  if (normal) *normal = h.normal;
  return h.t;
}

const Primitive& only(const World& w) {
  return w.bounded_primitives().empty() ? w.unbounded_primitives().at(0)
                                        : w.bounded_primitives().at(0);
}

// The field of one sphere component at distance d.
double field(double d, double radius, double strength) {
  const double s = d * d / (radius * radius);
  return s < 1 ? strength * (1 - s) * (1 - s) : 0;
}

// The root of f in [lo, hi] (f changes sign there), by bisection.
template <class F>
double root(F f, double lo, double hi) {
  const bool up = f(lo) < 0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    ((f(mid) < 0) == up ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::string error_of(const std::string& text, const fs::path& dir = ".") {
  try {
    Parser p;
    p.parse_string(text, "scene.pov", dir);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(BuiltinBlob, OneComponentIsASphere) {
  // S (1 - (d/r)^2)^2 = T at d = r sqrt(1 - sqrt(T / S)).
  const double r = 2, S = 1.5, T = 0.5;
  const double radius = r * std::sqrt(1 - std::sqrt(T / S));
  const World sphere = world_of(fmt::format("sphere {{ <0.3, -0.2, 0.1>, {:.17g} }}", radius));
  for (const char* blob : {"blob { threshold 0.5 sphere { <0.3, -0.2, 0.1>, 2, 1.5 } }",
                           "blob { threshold 0.5 sphere { <0.3, -0.2, 0.1>, 2, strength 1.5 } }",
                           "blob { threshold 0.5 component 1.5, 2, <0.3, -0.2, 0.1> }",
                           "blob { threshold 0.5 sphere { 0, 2, 1.5 } translate <0.3, -0.2, 0.1> }",
                           "blob { threshold 0.5 sphere { 0, 2, 1.5 translate <0.3, -0.2, 0.1> } "
                           "sturm hierarchy off }"}) {
    const World w = world_of(blob);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    int hits = 0;
    for (int i = 0; i < 2000; ++i) {
      const Ray ray{Vec3(u(rng) * 2, u(rng) * 2, -5),
                    normalize(Vec3(u(rng) * 0.3, u(rng) * 0.3, 1))};
      Vec3 nb, ns;
      const double tb = hit_t(w, ray, &nb), ts = hit_t(sphere, ray, &ns);
      if ((tb == kInfinity) != (ts == kInfinity)) {
        EXPECT_LT(std::abs(dot(ns, ray.d)), 1e-3) << blob << " ray " << i;  // grazing only
        continue;
      }
      if (ts == kInfinity) continue;
      ++hits;
      EXPECT_NEAR(tb, ts, 1e-9) << blob << " ray " << i;
      EXPECT_NEAR(dot(nb, ns), 1, 1e-9) << blob << " ray " << i;
    }
    EXPECT_GT(hits, 300) << blob;
    const Primitive& p = only(w);
    EXPECT_TRUE(inside(p, w.geometry(), {0.3, -0.2, 0.1}));
    EXPECT_TRUE(inside(p, w.geometry(), {0.3 + radius * 0.99, -0.2, 0.1}));
    EXPECT_FALSE(inside(p, w.geometry(), {0.3 + radius * 1.01, -0.2, 0.1}));
  }
}

TEST(BuiltinBlob, TwoComponentsAddTheirFields) {
  const World w =
      world_of("blob { threshold 0.6 sphere { <-0.5, 0, 0>, 1, 1 } sphere { <0.5, 0, 0>, 1, 1 } }");
  auto sum = [](double x) { return field(x + 0.5, 1, 1) + field(x - 0.5, 1, 1) - 0.6; };
  // Along the axis: the outer side of the left sphere's part.
  const double x0 = root(sum, -1.5, -0.5);
  EXPECT_NEAR(hit_t(w, {{-5, 0, 0}, {1, 0, 0}}), 5 + x0, 1e-9);
  // Across the middle, where both fields meet: each alone is below the threshold there.
  auto across = [](double y) {
    const double d = std::sqrt(0.25 + y * y);
    return 2 * field(d, 1, 1) - 0.6;
  };
  const double y0 = root(across, 0, 0.87);
  EXPECT_GT(y0, 0.3);
  EXPECT_LT(field(std::sqrt(0.25 + y0 * y0), 1, 1), 0.6);
  Vec3 n;
  EXPECT_NEAR(hit_t(w, {{0, 5, 0}, {0, -1, 0}}, &n), 5 - y0, 1e-9);
  EXPECT_NEAR(n.y, 1, 1e-9);  // the gradient points straight out there
  EXPECT_TRUE(inside(only(w), w.geometry(), {0, 0, 0}));
}

TEST(BuiltinBlob, NegativeStrengthHollowsItOut) {
  const World w = world_of("blob { threshold 0.1 sphere { 0, 2, 1 } sphere { 0, 1, -1 } }");
  auto sum = [](double d) { return field(d, 2, 1) + field(d, 1, -1) - 0.1; };
  const double inner = root(sum, 0.01, 0.99), outer = root(sum, 1, 2);
  // From the hollow centre the ray meets the inner wall first, its normal pointing inwards.
  Vec3 n;
  EXPECT_NEAR(hit_t(w, {{0, 0, 0}, {1, 0, 0}}, &n), inner, 1e-9);
  EXPECT_NEAR(n.x, -1, 1e-9);
  EXPECT_NEAR(hit_t(w, {{0, 0, -5}, {0, 0, 1}}), 5 - outer, 1e-9);
  const Primitive& p = only(w);
  EXPECT_FALSE(inside(p, w.geometry(), {0, 0, 0}));
  EXPECT_TRUE(inside(p, w.geometry(), {0, 0.5 * (inner + outer), 0}));
}

TEST(BuiltinBlob, CylinderIsACapsuleAndComponentsTransform) {
  // A cylinder component: the distance from its axis, and from its end points beyond them.
  const double rho = std::sqrt(1 - std::sqrt(0.25));
  const World capsule =
      world_of("blob { threshold 0.25 cylinder { <-1, 0, 0>, <1, 0, 0>, 1, 1 } }");
  EXPECT_NEAR(hit_t(capsule, {{0.3, 5, 0}, {0, -1, 0}}), 5 - rho, 1e-9);
  EXPECT_NEAR(hit_t(capsule, {{-5, 0, 0}, {1, 0, 0}}), 4 - rho, 1e-9);
  Vec3 n;
  const Vec3 d = normalize(Vec3(1, 1, 0));
  EXPECT_NEAR(hit_t(capsule, {Vec3(1, 0, 0) + d * 5, -d}, &n), 5 - rho, 1e-9);
  EXPECT_NEAR(dot(n, d), 1, 1e-9);
  // Component transforms: a sphere scaled along x is an ellipsoid; the blob's own transform
  // moves it all.
  const World ellipsoid =
      world_of("blob { threshold 0.25 sphere { 0, 1, 1 scale <2, 1, 1> } translate 3*y }");
  EXPECT_NEAR(hit_t(ellipsoid, {{-5, 3, 0}, {1, 0, 0}}), 5 - 2 * rho, 1e-9);
  EXPECT_NEAR(hit_t(ellipsoid, {{0, 8, 0}, {0, -1, 0}}), 5 - rho, 1e-9);
  // A cylinder turned by its own rotate: now along y.
  const World turned =
      world_of("blob { threshold 0.25 cylinder { <-1, 0, 0>, <1, 0, 0>, 1, 1 rotate 90*z } }");
  EXPECT_NEAR(hit_t(turned, {{0, 5, 0}, {0, -1, 0}}), 4 - rho, 1e-9);
}

TEST(BuiltinBlob, CrossingsInCsg) {
  // A blob sphere of radius 1 cut in half by a box, and a box with a blob-shaped hollow.
  const World w = world_of(
      "intersection { blob { threshold 0.25 sphere { 0, 1.41421356237, 1 } } box { <-2, -2, -2>, "
      "<2, 0, 2> } translate x*10 }\n"
      "difference { box { -2, 2 } blob { threshold 0.25 sphere { 0, 1.41421356237, 1 } } "
      "translate x*20 }\n");
  // Radius sqrt(2) * sqrt(1 - 0.5) = 1.
  EXPECT_NEAR(hit_t(w, {{10, -5, 0}, {0, 1, 0}}), 4, 1e-9);
  EXPECT_NEAR(hit_t(w, {{10, 5, 0}, {0, -1, 0}}), 5, 1e-9);  // the box's cut face at y = 0
  Vec3 n;
  EXPECT_NEAR(hit_t(w, {{20, 0, 0}, {1, 0, 0}}, &n), 1, 1e-9);  // the hollow's wall
  EXPECT_NEAR(n.x, -1, 1e-9);
  EXPECT_NEAR(hit_t(w, {{20, 5, 0.5}, {0, -1, 0}}), 3, 1e-9);  // the box's top
}

TEST(BuiltinBlob, RefusalsNameTheirPlace) {
  EXPECT_EQ(error_of("blob { sphere { 0, 1, 1 pigment { rgb 1 } } }")
                .rfind("scene.pov:1:25: a 'pigment' on a blob component", 0),
            0u)
      << error_of("blob { sphere { 0, 1, 1 pigment { rgb 1 } } }");
  EXPECT_NE(error_of("blob { sphere { 0, 1, 1 pigment { rgb 1 } } }")
                .find("outside the built-in engine's subset (try --engine povray)"),
            std::string::npos);
  EXPECT_EQ(error_of("blob { threshold 0 sphere { 0, 1, 1 } }")
                .rfind("scene.pov:1:18: a blob 'threshold'", 0),
            0u);
  EXPECT_EQ(error_of("blob { pigment { rgb 1 } }"),
            "scene.pov:1:1: a blob needs at least one component");
  EXPECT_EQ(error_of("blob { cylinder { 0, 0, 1, 1 } }"),
            "scene.pov:1:19: a blob cylinder's two end points must differ");
  EXPECT_EQ(error_of("blob { sphere { 0, -1, 1 } }"),
            "scene.pov:1:20: a blob sphere's radius must be positive");
  EXPECT_EQ(error_of("height_field { function 10, 10 { x } }"),
            "scene.pov:1:16: 'height_field { function ... }' (functions) is outside the built-in "
            "engine's subset (try --engine povray)");
  EXPECT_EQ(error_of("height_field { tga \"a.tga\" }"),
            "scene.pov:1:16: a height_field from a 'tga' file is outside the built-in engine's "
            "subset (try --engine povray) (it reads PNG, GIF and POT files)");
  EXPECT_EQ(error_of("height_field { \"a.jpg\" }"),
            "scene.pov:1:16: a height_field from \"a.jpg\" (not a .png or .gif file) is outside "
            "the built-in engine's subset (try --engine povray) (it reads PNG, GIF and POT files)");
  EXPECT_EQ(error_of("height_field { \"missing.png\" }"),
            "scene.pov:1:16: cannot find the height_field image \"missing.png\"");
}

// ---------------------------------------------------------------------------------------
// Height fields.

// Writes a PNG of w x h pixels of `channels` samples each (8 or 16 bits, big-endian in
// `bytes`); palette: `type` PNG_COLOR_TYPE_PALETTE with 256 grey entries.
void write_png(const fs::path& path, int w, int h, int type, int bits,
               const std::vector<png_byte>& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_TRUE(f);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_init_io(png, f);
  png_set_IHDR(png, info, w, h, bits, type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_color palette[256];
  if (type == PNG_COLOR_TYPE_PALETTE) {
    for (int i = 0; i < 256; ++i) palette[i] = {png_byte(255 - i), png_byte(i), png_byte(i / 2)};
    png_set_PLTE(png, info, palette, 256);
  }
  png_write_info(png, info);
  const std::size_t stride = bytes.size() / h;
  for (int y = 0; y < h; ++y) png_write_row(png, bytes.data() + stride * y);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() /
           ("builtin_hf_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// A random 8-bit grey image of w x h and its heights as POV-Ray reads them (y from 0 to 1;
// row z = 0 is the image's bottom row).
std::vector<double> grey_image(const fs::path& file, int w, int h, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<png_byte> bytes(static_cast<std::size_t>(w * h));
  for (png_byte& b : bytes) b = png_byte(rng() % 256);
  write_png(file, w, h, PNG_COLOR_TYPE_GRAY, 8, bytes);
  std::vector<double> heights(bytes.size());
  for (int z = 0; z < h; ++z)
    for (int x = 0; x < w; ++x)
      heights[z * w + x] =
          static_cast<unsigned short>(float(bytes[(h - 1 - z) * w + x]) / 255.0f * 65535.0f) /
          65536.0;
  return heights;
}

// The nearest crossing of the two triangles per cell POV-Ray makes, by brute force.
double brute_force(const std::vector<double>& y, int w, int h, const Ray& r) {
  double best = kInfinity;
  auto v = [&](int x, int z) {
    return Vec3(double(x) / (w - 1), y[z * w + x], double(z) / (h - 1));
  };
  for (int z = 0; z + 1 < h; ++z) {
    for (int x = 0; x + 1 < w; ++x) {
      best = std::min(
          best, intersect_triangle(v(x, z), v(x + 1, z), v(x, z + 1), r.o, r.d, 0, kInfinity));
      best = std::min(best, intersect_triangle(v(x + 1, z + 1), v(x, z + 1), v(x + 1, z), r.o, r.d,
                                               0, kInfinity));
    }
  }
  return best;
}

TEST(BuiltinHeightField, MatchesBruteForceTriangles) {
  const TempDir dir;
  const int w = 9, h = 7;
  const std::vector<double> y = grey_image(dir.path / "hf.png", w, h, 3);
  const World hf = world_of("height_field { png \"hf.png\" }", dir.path);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  int hits = 0;
  for (int i = 0; i < 3000; ++i) {
    const Vec3 o(u(rng) * 3 - 1, 2 + u(rng), u(rng) * 3 - 1);
    const Vec3 target(u(rng), u(rng), u(rng));
    const Ray r{o, normalize(target - o)};
    const double want = brute_force(y, w, h, r), got = hit_t(hf, r);
    if (want == kInfinity) {
      EXPECT_EQ(got, kInfinity) << i;
      continue;
    }
    ++hits;
    EXPECT_NEAR(got, want, 1e-9) << i;
  }
  EXPECT_GT(hits, 1000);
  // Nearly horizontal rays cross many cells and may cross the surface many times.
  for (int i = 0; i < 2000; ++i) {
    const Vec3 o(-1, u(rng), u(rng));
    const Ray r{o, normalize(Vec3(1, (u(rng) - 0.5) * 0.2, (u(rng) - 0.5) * 0.5))};
    const double want = brute_force(y, w, h, r), got = hit_t(hf, r);
    if (want == kInfinity) {
      EXPECT_EQ(got, kInfinity) << "horizontal " << i;
    } else {
      EXPECT_NEAR(got, want, 1e-9) << "horizontal " << i;
    }
  }
}

TEST(BuiltinHeightField, NoRayEscapesBetweenCells) {
  const TempDir dir;
  const int w = 6, h = 6;
  grey_image(dir.path / "hf.png", w, h, 5);
  const World hf = world_of("height_field { png \"hf.png\" scale <5, 1, 5> }", dir.path);
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(0, 1);
  // Rays aimed at the grid's inner vertices and edges (the cells' shared borders) from every
  // side: each one meets the surface.
  int escaped = 0, aimed = 0;
  for (int z = 0; z < h; ++z) {
    for (int x = 0; x < w; ++x) {
      for (int k = 0; k < 40; ++k) {
        const double along = k % 2 ? u(rng) : 0;  // a vertex, or a point on the edge after it
        const bool on_x = k % 4 < 2;
        const Vec3 target(5.0 * (x + (on_x ? along : 0)) / (w - 1), 0,
                          5.0 * (z + (on_x ? 0 : along)) / (h - 1));
        // The grid's inner vertices and edges (at its outer border a ray may round off it).
        if (!(target.x > 0 && target.x < 5 && target.z > 0 && target.z < 5)) continue;
        // Straight down onto the point, then slanted rays from every side aimed at the
        // surface point found: each one meets the surface no later than there.
        const Ray vertical{{target.x, 3, target.z}, {0, -1, 0}};
        ++aimed;
        const double tv = hit_t(hf, vertical);
        if (tv == kInfinity) {
          ++escaped;
          ADD_FAILURE() << "vertical " << target.x << " " << target.z;
          continue;
        }
        const Vec3 on = vertical.o + vertical.d * tv;
        const Vec3 o = on + Vec3(u(rng) * 4 - 2, 3, u(rng) * 4 - 2);
        const Ray slanted{o, normalize(on - o)};
        if (!(hit_t(hf, slanted) <= length(on - o) * (1 + 1e-9))) {
          ++escaped;
          ADD_FAILURE() << "slanted " << on.x << " " << on.z << " from " << o.x << " " << o.z
                        << " got " << hit_t(hf, slanted) << " want " << length(on - o);
        }
      }
    }
  }
  EXPECT_EQ(escaped, 0) << "of " << aimed;
}

TEST(BuiltinHeightField, HeightsFollowPovRaysRules) {
  const TempDir dir;
  // Palette: the index times 256. Colour (8 bits): red * 256 + green. 16-bit grey: the value.
  write_png(dir.path / "p.png", 2, 2, PNG_COLOR_TYPE_PALETTE, 8, {10, 20, 30, 255});
  write_png(dir.path / "c.png", 2, 2, PNG_COLOR_TYPE_RGB, 8,
            {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12});
  write_png(dir.path / "g.png", 2, 2, PNG_COLOR_TYPE_GRAY, 16,
            {0x12, 0x34, 0, 1, 0xff, 0xff, 0, 0});
  Parser parser;
  const Scene s = parser.parse_string(
      "height_field { png \"p.png\" } height_field { \"c.png\" } height_field { png \"g.png\" "
      "smooth water_level 0.3 }",
      "t.pov", dir.path);
  const HeightFieldShape& p = *s.objects[0].height_field;
  // Row z = 0 is the image's bottom row.
  EXPECT_EQ(p.at(0, 0), 30 * 256);
  EXPECT_EQ(p.at(1, 0), 255 * 256);
  EXPECT_EQ(p.at(0, 1), 10 * 256);
  const HeightFieldShape& c = *s.objects[1].height_field;
  EXPECT_EQ(c.at(0, 1), 1 * 256 + 2);
  EXPECT_EQ(c.at(1, 0), 10 * 256 + 11);
  const HeightFieldShape& g = *s.objects[2].height_field;
  EXPECT_EQ(g.at(0, 1), 0x1234);
  EXPECT_EQ(g.at(0, 0), 0xffff);
  EXPECT_TRUE(g.smooth);
  EXPECT_NEAR(g.bottom, 0.3 * 65536 - 0.001, 1e-9);
  // The unit square: the grid scaled by 1 / (size - 1) and the heights by 1 / 65536.
  const Vec3 corner = s.objects[1].transform.point({1, 65536, 1});
  EXPECT_NEAR(corner.x, 1, 1e-15);
  EXPECT_NEAR(corner.y, 1, 1e-15);
  EXPECT_NEAR(corner.z, 1, 1e-15);
}

// A GIF of w x h palette indices, LZW-coded with literal codes only (a clear code every 254
// of them keeps the code size at 9 bits).
void write_gif(const fs::path& path, int w, int h, const std::vector<unsigned char>& idx) {
  std::vector<unsigned char> f = {'G', 'I', 'F', '8', '7', 'a'};
  auto u16 = [&](int v) {
    f.push_back(static_cast<unsigned char>(v & 255));
    f.push_back(static_cast<unsigned char>(v >> 8));
  };
  u16(w);
  u16(h);
  f.insert(f.end(), {0xF7, 0, 0});
  for (int i = 0; i < 256; ++i) f.insert(f.end(), {static_cast<unsigned char>(i), 0, 0});
  f.push_back(0x2C);
  u16(0);
  u16(0);
  u16(w);
  u16(h);
  f.push_back(0);
  f.push_back(8);
  std::vector<unsigned char> data;
  std::size_t bit = 0;
  auto put = [&](int code) {
    for (int b = 0; b < 9; ++b, ++bit) {
      if (bit % 8 == 0) data.push_back(0);
      data.back() |= static_cast<unsigned char>(((code >> b) & 1) << (bit % 8));
    }
  };
  for (std::size_t i = 0; i < idx.size(); ++i) {
    if (i % 254 == 0) put(256);
    put(idx[i]);
  }
  put(257);
  for (std::size_t i = 0; i < data.size(); i += 255) {
    const std::size_t n = std::min<std::size_t>(255, data.size() - i);
    f.push_back(static_cast<unsigned char>(n));
    f.insert(f.end(), data.begin() + static_cast<std::ptrdiff_t>(i),
             data.begin() + static_cast<std::ptrdiff_t>(i + n));
  }
  f.push_back(0);
  f.push_back(';');
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(f.data()), static_cast<std::streamsize>(f.size()));
}

TEST(BuiltinHeightField, GifAndPotFiles) {
  const TempDir dir;
  // A POT: 3 x 2 heights, the left half the high bytes, the right half the low ones.
  write_gif(dir.path / "h.pot", 6, 2, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12});
  write_gif(dir.path / "i.gif", 6, 2, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12});
  Parser parser;
  const Scene s = parser.parse_string("height_field { pot \"h.pot\" } height_field { \"i.gif\" }",
                                      "t.pov", dir.path);
  const HeightFieldShape& pot = *s.objects[0].height_field;
  ASSERT_EQ(pot.nx, 3);
  EXPECT_EQ(pot.at(0, 1), 1 * 256 + 4);  // the image's top row is z = 1
  EXPECT_EQ(pot.at(2, 0), 9 * 256 + 12);
  const HeightFieldShape& gif = *s.objects[1].height_field;
  ASSERT_EQ(gif.nx, 6);
  EXPECT_EQ(gif.at(5, 0), 12 * 256);  // a palette image: the index times 256
  // A real LZW-coded GIF (Fractint's POT of POV-Ray's mtmand.pov, read as a GIF): its indices
  // map to the colours OpenImageIO reads from it, one colour per index.
  const fs::path real = "/usr/share/povray-3.7/include/mtmand.pot";
  if (!fs::exists(real)) GTEST_SKIP() << real << " (package povray-includes)";
  fs::copy_file(real, dir.path / "m.gif");
  HeightImage hi;
  std::string error;
  ASSERT_TRUE(read_height_gif(dir.path / "m.gif", false, hi, error)) << error;
  const DecodedImage rgb = read_image(dir.path / "m.gif");
  ASSERT_EQ(rgb.width, hi.width);
  ASSERT_EQ(rgb.height, hi.height);
  std::map<int, std::array<float, 3>> colour;
  int mismatched = 0;
  for (std::size_t i = 0; i < hi.heights.size(); ++i) {
    const std::array<float, 3> c = {rgb.pixels[i * rgb.channels], rgb.pixels[i * rgb.channels + 1],
                                    rgb.pixels[i * rgb.channels + 2]};
    const auto [it, fresh] = colour.emplace(static_cast<int>(hi.heights[i]), c);
    if (!fresh && it->second != c) ++mismatched;
  }
  EXPECT_EQ(mismatched, 0);
  EXPECT_GT(colour.size(), 50u);
}

TEST(BuiltinHeightField, WaterLevelInsideAndSmoothNormals) {
  const TempDir dir;
  // A ramp rising along x: heights 0, 64, 128, 192 (of 255) in every row.
  std::vector<png_byte> ramp;
  for (int z = 0; z < 4; ++z)
    for (int x = 0; x < 4; ++x) ramp.push_back(png_byte(64 * x));
  write_png(dir.path / "ramp.png", 4, 4, PNG_COLOR_TYPE_GRAY, 8, ramp);
  const World w = world_of(
      "height_field { \"ramp.png\" water_level 0.4 }\n"
      "height_field { \"ramp.png\" smooth translate x*10 }\n"
      "difference { box { <0, -1, 0>, <1, 2, 1> } height_field { \"ramp.png\" } translate x*20 "
      "}\n",
      dir.path);
  // Below the water level there is no surface: a ray down at x = 0.1 (height 0.05) misses, one
  // at x = 0.9 (height 0.68) hits.
  EXPECT_EQ(hit_t(w, {{0.1, 5, 0.5}, {0, -1, 0}}), kInfinity);
  auto grey = [](int v) {
    return static_cast<unsigned short>(float(v) / 255.0f * 65535.0f) / 65536.0;
  };
  const double y09 = grey(128) + (grey(192) - grey(128)) * 0.7;
  EXPECT_NEAR(hit_t(w, {{0.9, 5, 0.5}, {0, -1, 0}}), 5 - y09, 1e-9);
  // Inside: below the surface within the square, and below the water level.
  const Primitive* hf = nullptr;
  for (const Primitive& p : w.bounded_primitives())
    if (p.type == ShapeType::HeightField && primitive_bounds(p, w.geometry()).hi.x < 2) hf = &p;
  ASSERT_NE(hf, nullptr);
  EXPECT_TRUE(inside(*hf, w.geometry(), {0.1, 0.2, 0.5}));
  EXPECT_TRUE(inside(*hf, w.geometry(), {0.9, 0.5, 0.5}));
  EXPECT_FALSE(inside(*hf, w.geometry(), {0.9, 0.8, 0.5}));
  EXPECT_FALSE(inside(*hf, w.geometry(), {1.1, 0.1, 0.5}));
  // The box less the ground below the ramp: from below, the ray meets the ramp's underside.
  EXPECT_NEAR(hit_t(w, {{20.9, -5, 0.5}, {0, 1, 0}}), 5 + y09, 1e-9);
  // Smooth: the normal turns continuously across a cell border; flat it jumps.
  Vec3 a, b;
  hit_t(w, {{10 + 1.0 / 3 - 1e-7, 5, 0.5}, {0, -1, 0}}, &a);
  hit_t(w, {{10 + 1.0 / 3 + 1e-7, 5, 0.5}, {0, -1, 0}}, &b);
  EXPECT_NEAR(dot(a, b), 1, 1e-6);
  EXPECT_GT(a.y, 0);
}

// ---------------------------------------------------------------------------------------
// Polygons.

TEST(BuiltinPolygon, OutlinesWithHolesByTheEvenOddRule) {
  // POV-Ray's "O": a square with a square hole, in the x-y plane, then the same turned and
  // moved; and a triangle left open (closed by the parser) with 3D points in the plane x = 2.
  const World w = world_of(
      "polygon { 10, <0, 0>, <0, 6>, <4, 6>, <4, 0>, <0, 0>, <1, 1>, <1, 5>, <3, 5>, <3, 1>, "
      "<1, 1> }\n"
      "polygon { 10, <0, 0>, <0, 6>, <4, 6>, <4, 0>, <0, 0>, <1, 1>, <1, 5>, <3, 5>, <3, 1>, "
      "<1, 1> rotate 90*x translate 20*x }\n"
      "polygon { 3, <2, 0, 0>, <2, 1, 0>, <2, 0, 1> translate 40*x }\n"
      "polygon { 4, <0, 0>, <1, 1>, <2, 2>, <0, 0> translate 60*x }\n");
  Vec3 n;
  EXPECT_NEAR(hit_t(w, {{0.5, 0.5, -5}, {0, 0, 1}}, &n), 5, 1e-12);  // the rim
  EXPECT_NEAR(std::abs(n.z), 1, 1e-12);
  EXPECT_EQ(hit_t(w, {{2, 3, -5}, {0, 0, 1}}), kInfinity);       // the hole
  EXPECT_EQ(hit_t(w, {{5, 3, -5}, {0, 0, 1}}), kInfinity);       // outside
  EXPECT_NEAR(hit_t(w, {{3.5, 5.5, 5}, {0, 0, -1}}), 5, 1e-12);  // from behind
  // Turned by 90 about x: the outline now lies in the x-z plane (y = 0).
  EXPECT_NEAR(hit_t(w, {{20.5, 5, 0.5}, {0, -1, 0}}), 5, 1e-12);
  EXPECT_EQ(hit_t(w, {{22, 5, 3}, {0, -1, 0}}), kInfinity);
  // The open triangle was closed; a point off its hypotenuse is outside.
  EXPECT_NEAR(hit_t(w, {{45, 0.2, 0.2}, {-1, 0, 0}}), 3, 1e-12);
  EXPECT_EQ(hit_t(w, {{45, 0.7, 0.7}, {-1, 0, 0}}), kInfinity);
  // Collinear points give no surface (POV-Ray ignores the polygon); no inside anywhere.
  EXPECT_EQ(hit_t(w, {{60.5, 0.5, -5}, {0, 0, 1}}), kInfinity);
  for (const Primitive& p : w.bounded_primitives())
    EXPECT_FALSE(inside(p, w.geometry(), {0.5, 0.5, 0}));
  EXPECT_EQ(error_of("polygon { 2, <0, 0>, <1, 1> }"),
            "scene.pov:1:11: a polygon needs at least three points");
}

}  // namespace
}  // namespace dispatcher::builtin
