// The built-in engine's rendering: random numbers as pure functions, bit-identical pixels
// however an image is split (tiles, threads, sample ranges), the closed-form radiance of
// jobs/scenes/analytic.pov, the NaN guard, and the Engine interface.
#include "adapters/builtin/builtin_engine.h"
#include "adapters/builtin/render/sampling.h"
#include "adapters/builtin/render/tile_renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>

namespace dispatcher::builtin {
namespace {

const std::filesystem::path kScenes = std::filesystem::path(DISPATCHER_SOURCE_DIR) / "jobs/scenes";

std::filesystem::path write_scene(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "builtin_render_test";
  std::filesystem::create_directories(dir);
  const auto p = dir / name;
  std::ofstream(p) << text;
  return p;
}

EngineJob job_for(const std::filesystem::path& scene, int w, int h, int spp, int threads = 1) {
  EngineJob job;
  job.scene = scene;
  job.width = w;
  job.height = h;
  job.spp = spp;
  job.seed = 42;
  job.threads = threads;
  job.options.values["max_depth"] = 8LL;
  return job;
}

Bucket bucket(Rect r, int s0, int s1, int frame = 1, int id = 0) {
  Bucket b;
  b.id = id;
  b.frame = frame;
  b.rect = r;
  b.sample_begin = s0;
  b.sample_end = s1;
  return b;
}

// Renders the whole image as one list of floats, cutting it into tiles of tw x th.
std::vector<float> render_tiled(Engine& e, int w, int h, int spp, int tw, int th) {
  std::vector<float> image(static_cast<std::size_t>(w) * h * 3, -1.0f);
  for (int y = 0; y < h; y += th) {
    for (int x = 0; x < w; x += tw) {
      const Rect r{x, y, std::min(w, x + tw), std::min(h, y + th)};
      const Tile t = e.render(bucket(r, 0, spp));
      EXPECT_EQ(t.pixels.size(), static_cast<std::size_t>(r.area()) * 3);
      for (int j = 0; j < r.height(); ++j) {
        std::memcpy(&image[(static_cast<std::size_t>(y + j) * w + x) * 3],
                    &t.pixels[static_cast<std::size_t>(j) * r.width() * 3],
                    sizeof(float) * 3 * r.width());
      }
    }
  }
  return image;
}

// A scene that switches on everything the integrator does.
const char* kEverything = R"(
  #include "colors.inc"
  global_settings { assumed_gamma 1.0 }
  camera { location <0, 2, -6> look_at <0, 0.7, 0> right x*image_width/image_height angle 50
           aperture 0.1 focal_point <0, 0.7, 0> }
  light_source { <-5, 8, -5> color White }
  light_source { <5, 4, -2> color rgb <0.3, 0.3, 0.5> fade_distance 5 fade_power 2 }
  background { color rgb <0.2, 0.3, 0.5> }
  plane { y, 0 pigment { Gray60 } finish { reflection 0.1 } }
  sphere { <-1.5, 0.7, 0>, 0.7 pigment { Red } finish { phong 0.6 } }
  sphere { <0, 0.7, 0.5>, 0.7 pigment { White } finish { reflection 0.9 diffuse 0 } }
  sphere { <1.5, 0.7, 0>, 0.7 pigment { rgbf <1, 1, 1, 0.9> } interior { ior 1.5 } }
  box { <-0.4, 0, -0.4>, <0.4, 0.8, 0.4> rotate y*25 translate <0.5, 0, -1.8> pigment { Blue } }
  sphere { 0, 0.3 scale <2, 1, 1> translate <-1, 0.3, -1.8> pigment { Green } }
  triangle { <2, 0, 2>, <3, 0, 1>, <2.5, 1.5, 1.5> pigment { Yellow } no_shadow }
  union { sphere { <-2.5, 0.3, -1>, 0.3 } sphere { <-2.5, 0.9, -1>, 0.2 }
          pigment { rgbt <1, 0.5, 0, 0.5> } }
)";

TEST(BuiltinSampling, PureFunctionOfItsFiveCoordinates) {
  for (std::uint32_t d = 0; d < 50; ++d) {
    const PixelSampler s(17, 23, 5, 99);
    EXPECT_EQ(s.get(d), sample_uniform(17, 23, 5, d, 99));
    EXPECT_EQ(s.get(d), PixelSampler(17, 23, 5, 99).get(d));  // no hidden state
  }
  // Every coordinate matters.
  const double base = sample_uniform(1, 2, 3, 4, 5);
  EXPECT_NE(base, sample_uniform(2, 2, 3, 4, 5));
  EXPECT_NE(base, sample_uniform(1, 3, 3, 4, 5));
  EXPECT_NE(base, sample_uniform(1, 2, 4, 4, 5));
  EXPECT_NE(base, sample_uniform(1, 2, 3, 5, 5));
  EXPECT_NE(base, sample_uniform(1, 2, 3, 4, 6));
  EXPECT_NE(sample_uniform(1, 2, 0, 0, 0), sample_uniform(2, 1, 0, 0, 0));  // x, y not mixed up
  // Uniform on [0, 1).
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = sample_uniform(i % 640, i / 640, i % 7, i % 13, 1);
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);
  EXPECT_NEAR(sum2 / n, 1.0 / 3, 0.005);
}

TEST(BuiltinSampling, CosineHemisphereStaysAboveTheNormal) {
  const Vec3 n = normalize(Vec3(0.3, -0.5, 0.8));
  double mean_cos = 0;
  const int count = 20000;
  for (int i = 0; i < count; ++i) {
    const Vec3 d =
        sample_cosine_hemisphere(n, sample_uniform(i, 0, 0, 0, 3), sample_uniform(i, 0, 0, 1, 3));
    EXPECT_NEAR(length(d), 1, 1e-12);
    EXPECT_GE(dot(d, n), -1e-12);
    mean_cos += dot(d, n);
  }
  EXPECT_NEAR(mean_cos / count, 2.0 / 3, 0.01);  // E[cos] under the cosine density
}

TEST(BuiltinRender, TilesAndThreadsGiveBitIdenticalPixels) {
  const auto scene = write_scene("everything.pov", kEverything);
  const int w = 41, h = 29, spp = 6;
  BuiltinEngine one;
  one.prepare(job_for(scene, w, h, spp, 1));
  const std::vector<float> full = render_tiled(one, w, h, spp, w, h);
  for (float v : full) ASSERT_TRUE(std::isfinite(v) && v >= 0);
  const std::vector<float> tiled = render_tiled(one, w, h, spp, 7, 5);
  const std::vector<float> strips = render_tiled(one, w, h, spp, 1, 13);
  BuiltinEngine three;
  three.prepare(job_for(scene, w, h, spp, 3));
  const std::vector<float> threaded = render_tiled(three, w, h, spp, w, h);
  const std::vector<float> threaded_tiles = render_tiled(three, w, h, spp, 16, 3);
  ASSERT_EQ(full.size(), tiled.size());
  EXPECT_EQ(0, std::memcmp(full.data(), tiled.data(), full.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(full.data(), strips.data(), full.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(full.data(), threaded.data(), full.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(full.data(), threaded_tiles.data(), full.size() * sizeof(float)));
  // The image is not trivially constant, and the seed matters.
  std::set<float> distinct(full.begin(), full.end());
  EXPECT_GT(distinct.size(), 500u);
  auto other = job_for(scene, w, h, spp, 1);
  other.seed = 43;
  BuiltinEngine reseeded;
  reseeded.prepare(other);
  const std::vector<float> different = render_tiled(reseeded, w, h, spp, w, h);
  EXPECT_NE(0, std::memcmp(full.data(), different.data(), full.size() * sizeof(float)));
  const std::set<std::string> features = [&] {
    const auto f = one.features();
    return std::set<std::string>(f.begin(), f.end());
  }();
  for (const char* f :
       {"point_lights", "reflection", "refraction", "transparency", "phong", "depth_of_field",
        "triangles", "boxes", "spheres", "planes", "transforms", "light_fade", "no_shadow"}) {
    EXPECT_TRUE(features.count(f)) << f;
  }
}

TEST(BuiltinRender, SampleRangesCombineToTheFullRender) {
  const auto scene = write_scene("everything_ranges.pov", kEverything);
  const int w = 24, h = 18;
  BuiltinEngine e;
  e.prepare(job_for(scene, w, h, 16, 2));
  const Rect r{3, 2, 21, 17};
  const Tile all = e.render(bucket(r, 0, 16));
  const Tile a = e.render(bucket(r, 0, 4));
  const Tile b = e.render(bucket(r, 4, 16));
  const Tile b1 = e.render(bucket(r, 4, 11));
  const Tile b2 = e.render(bucket(r, 11, 16));
  ASSERT_EQ(all.pixels.size(), a.pixels.size());
  for (std::size_t i = 0; i < all.pixels.size(); ++i) {
    const double want = all.pixels[i];
    const double two = (4.0 * a.pixels[i] + 12.0 * b.pixels[i]) / 16;
    const double three = (4.0 * a.pixels[i] + 7.0 * b1.pixels[i] + 5.0 * b2.pixels[i]) / 16;
    EXPECT_NEAR(two, want, 1e-5 * std::abs(want) + 1e-7) << i;
    EXPECT_NEAR(three, want, 1e-5 * std::abs(want) + 1e-7) << i;
  }
}

// jobs/scenes/analytic.pov: albedo <0.8, 0.6, 0.4> unit sphere at the origin, light
// I = <1, 0.9, 0.8> at <6, 8, -10>, camera at <0, 0, -5> looking at the origin, angle 30,
// right x*image_width/image_height, black background. Direct light only can reach the eye:
// L = albedo * I * max(0, cos theta).
struct Analytic {
  int w = 64, h = 48;
  Vec3 eye{0, 0, -5}, light{6, 8, -10};
  Color albedo{0.8, 0.6, 0.4}, intensity{1, 0.9, 0.8};
  // The camera ray through film position (fx, fy), y down, as POV-Ray defines it.
  Vec3 direction(double fx, double fy) const {
    const double right = static_cast<double>(w) / h;
    const double d = 0.5 * right / std::tan(15 * std::numbers::pi / 180);
    return normalize(Vec3(right * (fx / w - 0.5), 0.5 - fy / h, d));
  }
  // Radiance along that ray, and whether it sees the sphere.
  Color radiance(double fx, double fy, bool* hit = nullptr) const {
    const Vec3 d = direction(fx, fy);
    const double b = dot(eye, d), c = dot(eye, eye) - 1, disc = b * b - c;
    if (hit) *hit = disc >= 0;
    if (disc < 0) return Color(0);
    const Vec3 p = eye + d * (-b - std::sqrt(disc));
    const double cos_theta = std::max(0.0, dot(p, normalize(light - p)));  // normal = p
    return albedo * intensity * cos_theta;
  }
};

TEST(BuiltinRender, AnalyticSphereMatchesTheClosedForm) {
  const Analytic a;
  const int spp = 64;
  EngineJob job = job_for(kScenes / "analytic.pov", a.w, a.h, spp, 2);
  BuiltinEngine e;
  e.prepare(job);
  const Rect r{8, 4, 56, 44};
  const Tile t = e.render(bucket(r, 0, spp));
  EXPECT_EQ(t.bad_samples, 0);
  int interior = 0, lit = 0;
  for (int y = r.y0; y < r.y1; ++y) {
    for (int x = r.x0; x < r.x1; ++x) {
      const float* px = &t.pixels[((y - r.y0) * r.width() + (x - r.x0)) * 3];
      // (1) Against the closed form averaged over the very jitter positions the engine used
      // (dimensions 0 and 1 of each sample): equal up to rounding.
      Color mean(0);
      for (int s = 0; s < spp; ++s) {
        mean += a.radiance(x + sample_uniform(x, y, s, 0, job.seed),
                           y + sample_uniform(x, y, s, 1, job.seed));
      }
      mean = mean / spp;
      EXPECT_NEAR(px[0], mean.r, 2e-6 * mean.r + 1e-7) << x << "," << y;
      EXPECT_NEAR(px[1], mean.g, 2e-6 * mean.g + 1e-7) << x << "," << y;
      EXPECT_NEAR(px[2], mean.b, 2e-6 * mean.b + 1e-7) << x << "," << y;
      // (2) Against the value at the pixel centre, where the whole pixel sees the sphere:
      // the box filter's jitter over the smooth radiance stays within a small noise bound.
      bool corners = true, h1;
      for (int k = 0; k < 4; ++k) {
        a.radiance(x + (k & 1), y + (k >> 1), &h1);
        corners = corners && h1;
      }
      if (!corners) continue;
      ++interior;
      const Color centre = a.radiance(x + 0.5, y + 0.5);
      if (centre.r > 0.05) ++lit;
      EXPECT_NEAR(px[0], centre.r, 0.01) << x << "," << y;
      EXPECT_NEAR(px[1], centre.g, 0.01) << x << "," << y;
      EXPECT_NEAR(px[2], centre.b, 0.01) << x << "," << y;
    }
  }
  EXPECT_GT(interior, 800);
  EXPECT_GT(lit, 300);
}

TEST(BuiltinRender, DirectLightMatchesPovRaysDiffuseTerm) {
  // Looking straight at a sphere lit from the eye: cos theta = 1 at the centre pixel, so the
  // pixel is pigment * diffuse * I (no 1/pi, no 1/r^2).
  const auto scene = write_scene("head_on.pov", R"(
    camera { location <0, 0, -10> look_at 0 angle 2 }
    light_source { <0, 0, -1000>, rgb <2, 1, 0.5> }
    sphere { 0, 1 pigment { rgb <0.5, 0.5, 0.5> } finish { ambient 0 diffuse 0.6 } }
  )");
  BuiltinEngine e;
  e.prepare(job_for(scene, 9, 9, 16));
  const Tile t = e.render(bucket({4, 4, 5, 5}, 0, 16));
  EXPECT_NEAR(t.pixels[0], 0.5 * 0.6 * 2, 1e-3);
  EXPECT_NEAR(t.pixels[1], 0.5 * 0.6 * 1, 1e-3);
  EXPECT_NEAR(t.pixels[2], 0.5 * 0.6 * 0.5, 1e-3);
}

TEST(BuiltinRender, AmbientIsEmissionAndBackgroundIsSeen) {
  const auto scene = write_scene("ambient.pov", R"(
    global_settings { ambient_light rgb 1 }
    camera { location <0, 0, -10> look_at 0 angle 20 }
    background { rgb <0.1, 0.2, 0.3> }
    sphere { 0, 1 pigment { rgb <1, 0.5, 0.25> } finish { ambient 0.4 diffuse 0 } }
  )");
  BuiltinEngine e;
  e.prepare(job_for(scene, 16, 12, 4));
  const Tile centre = e.render(bucket({8, 6, 9, 7}, 0, 4));
  EXPECT_NEAR(centre.pixels[0], 0.4, 1e-6);
  EXPECT_NEAR(centre.pixels[1], 0.2, 1e-6);
  EXPECT_NEAR(centre.pixels[2], 0.1, 1e-6);
  const Tile corner = e.render(bucket({0, 0, 1, 1}, 0, 4));
  EXPECT_NEAR(corner.pixels[0], 0.1, 1e-6);
  EXPECT_NEAR(corner.pixels[2], 0.3, 1e-6);
}

TEST(BuiltinRender, MirrorAndFilterWeights) {
  // Seen head on, a black mirror with reflection 0.5 shows half the background; a filter
  // sphere with ior 1 tints the background once per crossing (twice); ior 1.5 loses light
  // only to Fresnel reflections, which here also end in the background.
  const auto scene = write_scene("weights.pov", "");
  auto centre = [&](const std::string& object) {
    std::ofstream(scene) << "camera { location <0, 0, -10> look_at 0 angle 4 }\n"
                            "background { rgb 0.8 }\n"
                         << object << "\n";
    BuiltinEngine e;
    e.prepare(job_for(scene, 9, 9, 64));
    const Tile t = e.render(bucket({4, 4, 5, 5}, 0, 64));
    return Color(t.pixels[0], t.pixels[1], t.pixels[2]);
  };
  const Color mirror =
      centre("sphere { 0, 1 pigment { rgb 0 } finish { ambient 0 diffuse 0 reflection 0.5 } }");
  EXPECT_NEAR(mirror.r, 0.4, 1e-6);
  EXPECT_NEAR(mirror.b, 0.4, 1e-6);
  const Color tinted =
      centre("sphere { 0, 1 pigment { rgbf <1, 0.5, 0.25, 1> } finish { ambient 0 diffuse 0 } }");
  EXPECT_NEAR(tinted.r, 0.8, 1e-6);
  EXPECT_NEAR(tinted.g, 0.8 * 0.25, 1e-6);
  EXPECT_NEAR(tinted.b, 0.8 * 0.0625, 1e-6);
  const Color glass = centre(
      "sphere { 0, 1 pigment { rgbf 1 } finish { ambient 0 diffuse 0 } interior { ior 1.5 } }");
  EXPECT_NEAR(glass.r, 0.8, 0.02);  // every path still ends in the background
  EXPECT_LE(glass.r, 0.8 + 1e-6);
}

TEST(BuiltinRender, GammaConvertsColours) {
  const auto scene = write_scene("gamma.pov", R"(
    global_settings { assumed_gamma 2.2 }
    camera { location <0, 0, -10> look_at 0 }
    background { rgb 0.5 }
  )");
  BuiltinEngine e;
  e.prepare(job_for(scene, 4, 4, 1));
  const Tile t = e.render(bucket({0, 0, 1, 1}, 0, 1));
  EXPECT_NEAR(t.pixels[0], std::pow(0.5, 2.2), 1e-6);
}

TEST(BuiltinTileRenderer, DropsNaNAndInfinitySamples) {
  const Bucket b = bucket({2, 3, 7, 6}, 0, 10);
  for (int threads : {1, 2, 4}) {
    const Tile t = render_tile(b, threads, [](int x, int y, int s) {
      const int k = (x + 3 * y + s) % 7;
      if (k == 0) return Color(std::nan(""), 1, 1);
      if (k == 1) return Color(1, std::numeric_limits<double>::infinity(), 1);
      return Color(1, 2, 3);
    });
    long long bad = 0;
    for (int y = 3; y < 6; ++y) {
      for (int x = 2; x < 7; ++x) {
        int good = 0;
        for (int s = 0; s < 10; ++s) {
          const int k = (x + 3 * y + s) % 7;
          if (k <= 1)
            ++bad;
          else
            ++good;
        }
        const float* px = &t.pixels[((y - 3) * 5 + (x - 2)) * 3];
        EXPECT_FLOAT_EQ(px[0], good / 10.0f);
        EXPECT_FLOAT_EQ(px[1], 2 * good / 10.0f);
        EXPECT_FLOAT_EQ(px[2], 3 * good / 10.0f);
      }
    }
    EXPECT_EQ(t.bad_samples, bad);
    EXPECT_GT(bad, 0);
    EXPECT_EQ(t.bucket, b);
    EXPECT_GE(t.seconds, 0);
  }
}

TEST(BuiltinEngine, InterfaceAndOptions) {
  const auto& specs = options();
  ASSERT_FALSE(specs.empty());
  EXPECT_EQ(specs[0].key, "max_depth");
  EXPECT_EQ(specs[0].type, OptionSpec::Type::Int);
  EXPECT_EQ(std::get<long long>(specs[0].default_value), 8);
  EXPECT_EQ(specs[0].min, 1);
  EXPECT_EQ(specs[0].max, 1000);
  EXPECT_FALSE(specs[0].help.empty());
  auto e = make_engine();
  const EngineJob job = job_for(kScenes / "demo.pov", 32, 24, 2);
  const Capabilities c = e->capabilities(job);
  EXPECT_TRUE(c.sample_ranges);
  EXPECT_EQ(c.block_grid, 0);
  EXPECT_EQ(c.channels, 3);
  e->prepare(job);
  const Tile t = e->render(bucket({0, 0, 32, 24}, 0, 2));
  EXPECT_EQ(t.channels, 3);
  EXPECT_EQ(t.encoding, Encoding::Linear);
  EXPECT_EQ(t.pixels.size(), 32u * 24 * 3);
  EXPECT_EQ(e->starts(), 1);
  // demo.pov's max_trace_level 8 and the option 8 agree.
  EXPECT_EQ(static_cast<BuiltinEngine&>(*e).max_depth(), 8);
  EXPECT_THROW(e->render(bucket({0, 0, 33, 24}, 0, 2)), FatalError);
  EXPECT_THROW(e->render(bucket({0, 0, 4, 4}, 3, 3)), FatalError);
}

TEST(BuiltinEngine, NotesWhatItDoesNotUse) {
  const auto scene =
      write_scene("blur.pov", "camera { aperture 0.2 blur_samples 20 focal_point <0,0,5> }\n");
  BuiltinEngine e;
  e.prepare(job_for(scene, 4, 4, 1));
  ASSERT_EQ(e.notes().size(), 1u);
  EXPECT_NE(e.notes()[0].find("blur_samples"), std::string::npos);
  const auto f = e.features();
  EXPECT_NE(std::find(f.begin(), f.end(), "depth_of_field"), f.end());
}

// The path model renders no media: a scene with them renders without them, with a note that
// names them (the classic model renders them); the report lists the feature.
TEST(BuiltinEngine, PathModelNotesMedia) {
  BuiltinEngine e;
  e.prepare(job_for(write_scene("media_path.pov",
                                "media { scattering { 1, rgb 0.1 } }\n"
                                "sphere { 0, 1 hollow interior { media { emission 1 } } }\n"),
                    4, 4, 1));
  const std::vector<std::string> f = e.features();
  EXPECT_NE(std::find(f.begin(), f.end(), "media"), f.end());
  const std::vector<std::string> notes = e.notes();
  EXPECT_EQ(std::count_if(notes.begin(), notes.end(),
                          [](const std::string& n) {
                            return n.find("path model does not model media") != std::string::npos;
                          }),
            1);
}

// What POV-Ray draws from its own random tables (noise patterns on surfaces and in the sky,
// their turbulence, rand())
// the engine draws from its own: a scene that uses them gets a note and a report feature
// naming them, and one that does not gets neither.
TEST(BuiltinEngine, NamesTheNoiseAndRandomNumbersItDrawsFromItsOwnTables) {
  const auto noisy = write_scene(
      "noisy.pov",
      "#declare S = seed(3);\n"
      "#declare f_noise3d = function { internal(76) }\n"
      "sphere { <rand(S), 0, 5>, 1 pigment { gradient x pigment_map { [0 rgb 1] [1 granite] } } }\n"
      "plane { y, -1 pigment { marble turbulence 0.5 } normal { bumps 0.3 } }\n"
      "box { -1, 1 translate z * 9 pigment { function { f_noise3d(x, y, z) } } }\n"
      "sky_sphere { pigment { wrinkles } }\n"
      "box { -1, 1 translate x * 9 pigment { pigment_pattern { crackle } } }\n");
  BuiltinEngine e;
  e.prepare(job_for(noisy, 4, 4, 1));
  const auto notes = e.notes();
  const auto f = e.features();
  EXPECT_NE(std::find(f.begin(), f.end(), "own_noise_patterns"), f.end());
  EXPECT_NE(std::find(f.begin(), f.end(), "own_random_numbers"), f.end());
  std::string all;
  for (const std::string& n : notes) all += n + "\n";
  EXPECT_NE(all.find("(bozo, crackle, f_noise3d, granite, turbulence, wrinkles)"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("noisy.pov:3:11: rand()"), std::string::npos) << all;

  const auto plain =
      write_scene("plain_patterns.pov",
                  "#declare S = seed(3);\n"
                  "sphere { <0, 0, 5>, 1 pigment { onion } normal { gradient x 0.5 } }\n");
  BuiltinEngine p;
  p.prepare(job_for(plain, 4, 4, 1));
  for (const std::string& n : p.notes()) {
    EXPECT_EQ(n.find("own noise"), std::string::npos) << n;
    EXPECT_EQ(n.find("rand()"), std::string::npos) << n;
  }
  const auto g = p.features();
  EXPECT_EQ(std::find(g.begin(), g.end(), "own_noise_patterns"), g.end());
  EXPECT_EQ(std::find(g.begin(), g.end(), "own_random_numbers"), g.end());
}

TEST(BuiltinEngine, MaxTraceLevelCapsTheOption) {
  const auto scene = write_scene("trace_level.pov", "global_settings { max_trace_level 3 }\n");
  BuiltinEngine e;
  e.prepare(job_for(scene, 4, 4, 1));
  EXPECT_EQ(e.max_depth(), 3);
  auto job = job_for(scene, 4, 4, 1);
  job.options.values["max_depth"] = 2LL;
  e.prepare(job);
  EXPECT_EQ(e.max_depth(), 2);
}

TEST(BuiltinEngine, BadScenesAreFatalErrorsWithLocation) {
  const auto scene = write_scene("bad.pov", "sphere { 0, 1 }\nparametric { }\n");
  BuiltinEngine e;
  try {
    e.prepare(job_for(scene, 4, 4, 1));
    FAIL() << "no error";
  } catch (const FatalError& err) {
    EXPECT_EQ(std::string(err.what()), scene.string() +
                                           ":2:1: 'parametric' is outside the "
                                           "built-in engine's subset (try --engine povray)");
  }
}

// POV-Ray renders a still without animation options, so its scene sees frame_number 0
// whatever the job calls the frame; in an animation, the frame.
TEST(BuiltinEngine, FrameNumberIsPovraysZeroForAStill) {
  EXPECT_EQ(BuiltinEngine::frame_number_of({1}, 1), 0);
  EXPECT_EQ(BuiltinEngine::frame_number_of({5}, 5), 0);
  EXPECT_EQ(BuiltinEngine::frame_number_of({1, 2, 3}, 2), 2);
}

TEST(BuiltinEngine, FramesFollowTheClock) {
  // The sphere moves from x = -1 (clock 0, frame 1) to x = 1 (clock 1, frame 3).
  const auto scene = write_scene("clock.pov", R"(
    camera { location <0, 0, -10> look_at 0 angle 30 }
    light_source { <0, 0, -10>, rgb 1 }
    #declare X = clock * 2 - 1;
    sphere { <X, 0, 0>, 0.5 pigment { rgb 1 } finish { ambient 0 diffuse 1 }
             #if (frame_number = 2) scale 2 #end }
  )");
  auto job = job_for(scene, 40, 30, 2);
  job.frames = {1, 2, 3};
  BuiltinEngine e;
  e.prepare(job);
  EXPECT_DOUBLE_EQ(e.clock_for(1), 0);
  EXPECT_DOUBLE_EQ(e.clock_for(2), 0.5);
  EXPECT_DOUBLE_EQ(e.clock_for(3), 1);
  const Rect all{0, 0, 40, 30};
  const Tile f1 = e.render(bucket(all, 0, 2, 1));
  const Tile f3 = e.render(bucket(all, 0, 2, 3));
  const Tile f2 = e.render(bucket(all, 0, 2, 2));
  const Tile f1again = e.render(bucket(all, 0, 2, 1));
  auto brightness_left_right = [](const Tile& t) {
    double left = 0, right = 0;
    for (int y = 0; y < 30; ++y)
      for (int x = 0; x < 40; ++x) (x < 20 ? left : right) += t.pixels[(y * 40 + x) * 3];
    return std::pair{left, right};
  };
  EXPECT_GT(brightness_left_right(f1).first, brightness_left_right(f1).second);
  EXPECT_LT(brightness_left_right(f3).first, brightness_left_right(f3).second);
  EXPECT_EQ(f1.pixels, f1again.pixels);
  EXPECT_NE(f2.pixels, f1.pixels);
  const auto features = e.features();
  EXPECT_NE(std::find(features.begin(), features.end(), "animation"), features.end());
  // A single frame has clock 0.
  auto single = job_for(scene, 40, 30, 2);
  single.frames = {5};
  BuiltinEngine s;
  s.prepare(single);
  EXPECT_DOUBLE_EQ(s.clock_for(5), 0);
}

TEST(BuiltinEngine, ShippedScenesParse) {
  for (const char* name : {"demo.pov", "bench.pov", "analytic.pov"}) {
    BuiltinEngine e;
    EXPECT_NO_THROW(e.prepare(job_for(kScenes / name, 16, 12, 1))) << name;
    const Tile t = e.render(bucket({0, 0, 16, 12}, 0, 1));
    EXPECT_EQ(t.bad_samples, 0) << name;
  }
}

}  // namespace
}  // namespace dispatcher::builtin

namespace dispatcher::builtin {
namespace {

EngineJob classic_job(const std::filesystem::path& scene, int w, int h, int spp, int threads = 1) {
  EngineJob job = job_for(scene, w, h, spp, threads);
  job.options.values["model"] = std::string("classic");
  return job;
}

// Every feature the classic model has, for the split-invariance tests.
const char* kClassicEverything = R"(
  #version 3.7;
  #include "colors.inc"
  global_settings { assumed_gamma 1.0 max_trace_level 6 }
  camera { location <0, 2, -6> look_at <0, 0.7, 0> right x*image_width/image_height angle 50 }
  light_source { <-5, 8, -5> color White area_light <1, 0, 0>, <0, 0, 1>, 3, 3 jitter adaptive 1 }
  light_source { <5, 4, -2> color rgb <0.3, 0.3, 0.5> spotlight point_at 0 radius 20 falloff 30 }
  sky_sphere { pigment { gradient y color_map { [0 rgb <0.8, 0.8, 1>] [1 rgb <0.1, 0.2, 0.6>] } } }
  plane { y, 0 pigment { checker Gray60, Gray30 } finish { reflection 0.1 } }
  sphere { <-1.5, 0.7, 0>, 0.7 pigment { Red } finish { phong 0.6 specular 0.4 } }
  sphere { <1.5, 0.7, 0>, 0.7 pigment { rgbf <1, 1, 1, 0.9> } interior { ior 1.5 fade_distance 1 fade_power 2 } }
  difference { box { <-0.5, 0.01, -0.5>, <0.5, 1, 0.5> } sphere { <0, 1, 0>, 0.5 }
               rotate y*25 translate <0.2, 0, -1.6> pigment { Blue } }
  torus { 0.4, 0.1 translate <-0.5, 0.12, -2> pigment { Yellow } finish { metallic reflection { 0.3 metallic } } }
)";

TEST(BuiltinClassic, ModelOptionAndItsDefault) {
  const auto& specs = options();
  const auto it = std::find_if(specs.begin(), specs.end(),
                               [](const OptionSpec& s) { return s.key == "model"; });
  ASSERT_NE(it, specs.end());
  EXPECT_EQ(it->type, OptionSpec::Type::String);
  EXPECT_EQ(std::get<std::string>(it->default_value), "path");
  EXPECT_EQ(it->choices, (std::vector<std::string>{"path", "classic"}));
  const auto scene = write_scene("classic_model.pov", "global_settings { max_trace_level 9 }\n");
  BuiltinEngine e;
  e.prepare(classic_job(scene, 4, 4, 1));
  EXPECT_TRUE(e.classic());
  EXPECT_EQ(e.max_depth(), 9);  // POV-Ray's max_trace_level, not the path model's max_depth
  const auto plain = write_scene("classic_default_level.pov", "sphere { 0, 1 }\n");
  e.prepare(classic_job(plain, 4, 4, 1));
  EXPECT_EQ(e.max_depth(), 5);  // POV-Ray's default
  auto bad = classic_job(plain, 4, 4, 1);
  bad.options.values["model"] = std::string("radiosity");
  EXPECT_THROW(e.prepare(bad), FatalError);
}

// POV-Ray's terms at the centre of a sphere seen head on with the light behind the eye:
// cos = 1 for diffuse, Phong and specular alike.
TEST(BuiltinClassic, PovRaysTermsAtThePixelCentre) {
  const auto scene = write_scene("classic_terms.pov", R"(
    #version 3.7;
    global_settings { assumed_gamma 1.0 ambient_light rgb <1, 0.5, 1> }
    camera { location <0, 0, -10> look_at 0 angle 2 }
    light_source { <0, 0, -1000>, rgb <2, 1, 0.5> }
    sphere { 0, 1 pigment { rgb <0.5, 0.4, 0.2> }
             finish { ambient 0.2 emission 0.1 diffuse 0.6 brilliance 3 phong 0.3 specular 0.2 } }
  )");
  BuiltinEngine e;
  e.prepare(classic_job(scene, 9, 9, 1));
  const Tile t = e.render(bucket({4, 4, 5, 5}, 0, 1));
  const Color c{0.5, 0.4, 0.2}, light{2, 1, 0.5}, ambient_light{1, 0.5, 1};
  const Color want =
      c * ambient_light * 0.2 + c * 0.1 + c * light * 0.6 + light * 0.3 + light * 0.2;
  EXPECT_NEAR(t.pixels[0], want.r, 1e-6);
  EXPECT_NEAR(t.pixels[1], want.g, 1e-6);
  EXPECT_NEAR(t.pixels[2], want.b, 1e-6);
  EXPECT_EQ(t.encoding, Encoding::Linear);
}

// Constant media in a hollow box seen head on, by POV-Ray 3.7.0's method 3 (10 samples: 6
// sub-intervals): the background through exp(-a L) over the length L = 2 inside, plus the
// emission e L / 6 of each sub-intervals dimmed by the optical depth a L j / 6 of the j before
// it. The same media in an object that is not hollow are not seen (POV-Ray's rule).
TEST(BuiltinClassic, ConstantMediaAreExactAndNeedHollowObjects) {
  const char* scene = R"(
    #version 3.7;
    global_settings { assumed_gamma 1.0 }
    camera { location <0, 0, -10> look_at 0 angle 2 }
    background { rgb <0.2, 0.4, 0.6> }
    box { -1, 1 pigment { rgbt 1 } finish { ambient 0 diffuse 0 } HOLLOW
          interior { media { emission <0.3, 0.2, 0.1> absorption <0.5, 1, 2> } } }
  )";
  auto centre = [&](const std::string& name, const std::string& hollow) {
    std::string text = scene;
    text.replace(text.find("HOLLOW"), 6, hollow);
    BuiltinEngine e;
    e.prepare(classic_job(write_scene(name, text), 9, 9, 1));
    const Tile t = e.render(bucket({4, 4, 5, 5}, 0, 1));
    return Color(t.pixels[0], t.pixels[1], t.pixels[2]);
  };
  const Color seen = centre("media_hollow.pov", "hollow");
  const double bg[3] = {0.2, 0.4, 0.6}, e[3] = {0.3, 0.2, 0.1}, a[3] = {0.5, 1, 2};
  const double got[3] = {seen.r, seen.g, seen.b};
  for (int i = 0; i < 3; ++i) {
    double emitted = 0;
    for (int j = 0; j < 6; ++j) emitted += e[i] * 2 / 6 * std::exp(-a[i] * 2 * j / 6);
    EXPECT_NEAR(got[i], bg[i] * std::exp(-a[i] * 2) + emitted, 1e-6) << i;
  }
  const Color unseen = centre("media_solid.pov", "");
  EXPECT_NEAR(unseen.r, 0.2, 1e-6);
  EXPECT_NEAR(unseen.g, 0.4, 1e-6);
  EXPECT_NEAR(unseen.b, 0.6, 1e-6);
}

// A scene without #version and assumed_gamma is written as traced (POV-Ray turns gamma off):
// such tiles are display-encoded, so the film writes them unchanged to PNG.
TEST(BuiltinClassic, LegacyScenesAreWrittenAsTraced) {
  const auto scene = write_scene("classic_legacy.pov", "background { rgb <0.3, 0.5, 2> }\n");
  BuiltinEngine e;
  EngineJob job = classic_job(scene, 4, 4, 1);
  job.output = "out.png";
  e.prepare(job);
  Tile t = e.render(bucket({0, 0, 1, 1}, 0, 1));
  EXPECT_EQ(t.encoding, Encoding::Display);
  EXPECT_NEAR(t.pixels[0], 0.3, 1e-6);
  EXPECT_NEAR(t.pixels[2], 1, 1e-6);  // clipped as POV-Ray clips
  job.output = "out.exr";
  e.prepare(job);
  t = e.render(bucket({0, 0, 1, 1}, 0, 1));
  EXPECT_EQ(t.encoding, Encoding::Linear);
  EXPECT_NEAR(t.pixels[0], std::pow((0.3 + 0.055) / 1.055, 2.4), 1e-6);
}

TEST(BuiltinClassic, TilesThreadsAndSampleRangesAreBitIdentical) {
  const auto scene = write_scene("classic_everything.pov", kClassicEverything);
  const int w = 37, h = 23, spp = 3;
  BuiltinEngine one;
  one.prepare(classic_job(scene, w, h, spp, 1));
  const std::vector<float> full = render_tiled(one, w, h, spp, w, h);
  for (float v : full) ASSERT_TRUE(std::isfinite(v) && v >= 0);
  BuiltinEngine three;
  three.prepare(classic_job(scene, w, h, spp, 3));
  const std::vector<float> tiled = render_tiled(three, w, h, spp, 5, 7);
  EXPECT_EQ(0, std::memcmp(full.data(), tiled.data(), full.size() * sizeof(float)));
  const Rect r{0, 0, w, h};
  const Tile a = one.render(bucket(r, 0, 1)), b = one.render(bucket(r, 1, 3));
  for (std::size_t i = 0; i < full.size(); ++i) {
    const double combined = (1.0 * a.pixels[i] + 2.0 * b.pixels[i]) / 3;
    EXPECT_NEAR(combined, full[i], 1e-5 * std::abs(full[i]) + 1e-7) << i;
  }
  std::set<float> distinct(full.begin(), full.end());
  EXPECT_GT(distinct.size(), 300u);
  const auto f = one.features();
  const std::set<std::string> features(f.begin(), f.end());
  for (const char* name : {"model_classic", "area_lights", "spotlights", "sky_sphere", "csg",
                           "tori", "patterns", "refraction", "interior_fade"}) {
    EXPECT_TRUE(features.count(name)) << name;
  }
}

// Two facing mirrors: the trace level and adc_bailout end the recursion, as in POV-Ray.
TEST(BuiltinClassic, TraceLevelAndAdcBailoutEndRecursion) {
  auto mirrors = [&](const std::string& globals) {
    const auto scene = write_scene(
        "classic_mirrors.pov",
        "#version 3.7;\nglobal_settings { assumed_gamma 1 " + globals +
            " }\n"
            "camera { location <0, 0, -0.5> look_at <0, 0, 1> angle 10 }\n"
            "background { rgb 1 }\n"
            "plane { z, 1 pigment { rgb 0 } finish { ambient 0 diffuse 0 reflection 0.5 } }\n"
            "plane { z, -1 pigment { rgb 0 } finish { ambient 0 diffuse 0 reflection 0.5 } }\n");
    BuiltinEngine e;
    e.prepare(classic_job(scene, 3, 3, 1));
    return e.render(bucket({1, 1, 2, 2}, 0, 1)).pixels[0];
  };
  EXPECT_FLOAT_EQ(mirrors("max_trace_level 5"), 0);  // rays die inside; black at level 5
  EXPECT_FLOAT_EQ(mirrors("max_trace_level 5 adc_bailout 0.2"), 0);
  const auto open = write_scene(
      "classic_open.pov",
      "#version 3.7;\nglobal_settings { assumed_gamma 1 }\n"
      "camera { location <0, 0, -0.5> look_at <0, 0, 1> angle 10 }\n"
      "background { rgb 1 }\n"
      "plane { z, 1 pigment { rgb 0 } finish { ambient 0 diffuse 0 reflection 0.5 } }\n");
  BuiltinEngine e;
  e.prepare(classic_job(open, 3, 3, 1));
  EXPECT_NEAR(e.render(bucket({1, 1, 2, 2}, 0, 1)).pixels[0], 0.5, 1e-6);
}

// The path model reads every new shape and texture too (no NaN, no crash).
TEST(BuiltinRender, PathModelRendersTheWholeSubset) {
  const auto scene = write_scene("path_everything.pov", kClassicEverything);
  BuiltinEngine e;
  e.prepare(job_for(scene, 24, 18, 4, 2));
  const Tile t = e.render(bucket({0, 0, 24, 18}, 0, 4));
  EXPECT_EQ(t.bad_samples, 0);
  double sum = 0;
  for (float v : t.pixels) sum += v;
  EXPECT_GT(sum, 10);
}

// area_illumination: nothing to change on a 1x1 area light (what Blender's exporter writes
// for a lamp), in either model; on a larger one the path model attenuates from each sampled
// point (a spotlight's cone seen from the lit point moves), and the classic model refuses it
// at its place in the file.
TEST(BuiltinEngine, AreaIllumination) {
  const std::string lamp =
      "camera { location <0, 2, -4> look_at 0 }\n"
      "plane { y, 0 pigment { rgb 1 } finish { ambient 0 } }\n"
      "light_source { <0, 3, 0> rgb 1 area_light <2, 0, 0>, <0, 0, 2>, 1, 1 ILLUM }\n";
  auto with = [&](const std::string& illum, const std::string& model, const std::string& name) {
    std::string text = lamp;
    text.replace(text.find("ILLUM"), 5, illum);
    EngineJob job = job_for(write_scene(name, text), 16, 12, 4);
    job.options.values["model"] = model;
    BuiltinEngine e;
    e.prepare(job);
    return e.render(bucket({0, 0, 16, 12}, 0, 4)).pixels;
  };
  for (const char* model : {"path", "classic"}) {
    EXPECT_EQ(with("area_illumination", model, "illum_on.pov"), with("", model, "illum_off.pov"))
        << model;
  }
  const std::string spot =
      "camera { location <0, 2, -4> look_at 0 }\n"
      "plane { y, 0 pigment { rgb 1 } finish { ambient 0 } }\n"
      "light_source { <0, 3, 0> rgb 1 spotlight point_at 0 radius 10 falloff 15\n"
      "  area_light <6, 0, 0>, <0, 0, 6>, 5, 5 ILLUM }\n";
  auto spot_with = [&](const std::string& illum, const std::string& model) {
    std::string text = spot;
    text.replace(text.find("ILLUM"), 5, illum);
    EngineJob job = job_for(write_scene("spot.pov", text), 16, 12, 8);
    job.options.values["model"] = model;
    BuiltinEngine e;
    e.prepare(job);
    return e.render(bucket({0, 0, 16, 12}, 0, 8)).pixels;
  };
  EXPECT_NE(spot_with("area_illumination", "path"), spot_with("", "path"));
  try {
    spot_with("area_illumination on", "classic");
    ADD_FAILURE() << "the classic model rendered area_illumination on a 5x5 light";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("spot.pov:4:41: 'area_illumination' on an area light"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace dispatcher::builtin

namespace dispatcher::builtin {
// Looking straight down the sky vector: POV-Ray warns and keeps the supplied right vector, so
// the camera still works, x to the right (the left-handed default) and z up the image.
TEST(BuiltinCamera, LookingAlongTheSkyKeepsTheRightVector) {
  CameraSpec spec;
  spec.location = {0, 5, 0};
  spec.look_at = Vec3(0, 0, 0);
  const Camera cam(spec, 40, 30);
  const Ray centre = cam.generate(20, 15, 0.5, 0.5);
  EXPECT_NEAR(centre.d.y / length(centre.d), -1, 1e-9);
  const Ray right = cam.generate(39, 15, 0.5, 0.5), top = cam.generate(20, 0, 0.5, 0.5);
  EXPECT_GT(right.d.x, 0);
  EXPECT_NEAR(right.d.z, 0, 1e-9);
  EXPECT_GT(top.d.z, 0);
  spec.right = {0, 1.33, 0};  // along the view too: nothing is left to keep
  EXPECT_THROW(Camera(spec, 40, 30), Error);
}
}  // namespace dispatcher::builtin
