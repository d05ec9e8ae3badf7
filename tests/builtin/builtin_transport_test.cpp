// The built-in path model's light transport: multiple importance sampling of emitters
// against either strategy alone, the photon map's caustic against its closed form and its
// independence of threads, the features a scene switches on, the firefly clamp, and the
// validation of the [builtin] transport keys.
#include "adapters/builtin/builtin_engine.h"
#include "adapters/builtin/render/integrator.h"
#include "adapters/builtin/render/scattering.h"
#include "adapters/builtin/render/world.h"
#include "adapters/builtin/sdl/parser.h"
#include "dispatcher/run/job.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>

namespace dispatcher::builtin {
namespace {

World world_of(const std::string& text, int w = 32, int h = 24) {
  Parser parser;
  parser.set_image_size(w, h);
  return World(parser.parse_string(text), w, h);
}

// Mean and variance of the samples of a block of pixels.
struct Estimate {
  double mean = 0, variance = 0;
};

Estimate estimate(const PathIntegrator& integrator, int w, int h, int spp) {
  double sum = 0, sum2 = 0;
  long long n = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int s = 0; s < spp; ++s) {
        const double v = integrator.sample(x, y, s).average();
        sum += v;
        sum2 += v * v;
        ++n;
      }
    }
  }
  Estimate e;
  e.mean = sum / n;
  e.variance = sum2 / n - e.mean * e.mean;
  return e;
}

// A floor under a large emitting sphere, nothing else: all light is the sphere's emission.
const char* kEmitterScene = R"(
  global_settings { assumed_gamma 1.0 }
  camera { location <0, 3, -4> look_at <0, 0, 0> angle 50 }
  background { color rgb 0 }
  plane { y, 0 pigment { color rgb 0.8 } finish { ambient 0 diffuse 1 } }
  sphere { <0, 1.3, 0>, 0.9 pigment { color rgb 1 } finish { ambient 0 diffuse 0 emission 2 } }
)";

// The pixel mean and variance of `world` (32x24, 64 spp) with MIS, light sampling only and
// BSDF sampling only, in that order; `check(i, integrator)` sees each integrator. The two
// single strategies must give MIS's mean within 4 standard errors of the difference.
template <class Check>
std::array<Estimate, 3> estimate_each_strategy(const World& world, TransportSettings settings,
                                               Check check) {
  const EmitterStrategy strategies[3] = {EmitterStrategy::Mis, EmitterStrategy::LightOnly,
                                         EmitterStrategy::BsdfOnly};
  const int w = 32, h = 24, spp = 64;
  std::array<Estimate, 3> e;
  for (int i = 0; i < 3; ++i) {
    settings.emitters = strategies[i];
    const PathIntegrator integrator(world, settings);
    check(i, integrator);
    e[i] = estimate(integrator, w, h, spp);
  }
  const double n = static_cast<double>(w) * h * spp;
  for (int i = 1; i < 3; ++i) {
    const double se = std::sqrt(e[0].variance / n + e[i].variance / n);
    EXPECT_NEAR(e[0].mean, e[i].mean, 4 * se) << "strategy " << i;
  }
  return e;
}

TEST(Mis, AgreesWithLightAndBsdfSamplingWithLessVariance) {
  const World world = world_of(kEmitterScene);
  TransportSettings settings;
  settings.max_depth = 2;  // the floor and the emitter: direct light only
  settings.seed = 7;
  const std::array<Estimate, 3> e =
      estimate_each_strategy(world, settings, [](int i, const PathIntegrator& integrator) {
        EXPECT_EQ(integrator.features().emitter_sampling, i != 2);
      });
  for (int i = 1; i < 3; ++i) EXPECT_LT(e[0].variance, e[i].variance) << "strategy " << i;
  std::printf(
      "emitter scene: mean MIS %.5f light %.5f bsdf %.5f; variance MIS %.5f light %.5f "
      "bsdf %.5f\n",
      e[0].mean, e[1].mean, e[2].mean, e[0].variance, e[1].variance, e[2].variance);
}

// The emitter over a rough gold floor and under a rough glass slab: the GGX lobes weigh emitter
// samples against their own with the same result as either strategy alone.
TEST(Mis, RoughSurfacesAgreeWithLightAndBsdfSampling) {
  const World world = world_of(R"(
    global_settings { assumed_gamma 1.0 }
    camera { location <0, 3, -4> look_at <0, 0, 0> angle 50 }
    background { color rgb 0 }
    plane { y, 0 pigment { color rgb <1, 0.8, 0.4> }
      finish { ambient 0 diffuse 0.3 specular 1 roughness 0.02 reflection { 1 metallic 1 } } }
    box { <-1, 0.3, -1.5>, <0, 0.4, 0> pigment { color rgbf 1 }
      finish { ambient 0 diffuse 0 specular 1 roughness 0.01 reflection { 0, 1 fresnel } }
      interior { ior 1.5 } }
    sphere { <0, 1.3, 0>, 0.9 pigment { color rgb 1 } finish { ambient 0 diffuse 0 emission 2 } }
  )");
  TransportSettings settings;
  settings.max_depth = 4;
  settings.seed = 3;
  const std::array<Estimate, 3> e = estimate_each_strategy(
      world, settings,
      [](int, const PathIntegrator& integrator) { EXPECT_TRUE(integrator.features().microfacet); });
  std::printf(
      "rough scene: mean MIS %.5f light %.5f bsdf %.5f; variance MIS %.5f light %.5f "
      "bsdf %.5f\n",
      e[0].mean, e[1].mean, e[2].mean, e[0].variance, e[1].variance, e[2].variance);
}

// A point light over a thin flat glass slab above a white floor.
const char* kSlabScene = R"(
  global_settings { assumed_gamma 1.0 }
  camera { location <0, 3, -4> look_at <0, 0, 0> }
  light_source { <0, 4, 0> color rgb 1 }
  plane { y, 0 pigment { color rgb 1 } finish { ambient 0 diffuse 1 } }
  box { <-0.5, 1, -0.5>, <0.5, 1.01, 0.5>
    pigment { color rgbt <1, 1, 1, 1> } finish { ambient 0 diffuse 0 } interior { ior 1.5 } }
)";

// A material of one lobe is that lobe whatever the draw (so the path makes no draw for it);
// of two, the draw decides.
TEST(Lobes, OneLobeNeedsNoDraw) {
  const double draws[] = {0, 1e-17, 0.3, 0.5, 0.999999, 1};
  for (int lobe = 0; lobe < 4; ++lobe) {
    Material m;
    m.p_diffuse = lobe == 0 ? 1 : 0;
    m.p_mirror = lobe == 1 ? 0.4 : 0;  // below 1, and still the only lobe
    m.p_transmission = lobe == 2 ? 1 : 0;
    ASSERT_TRUE(one_lobe(m)) << lobe;
    for (const double u : draws)
      EXPECT_EQ(choose_lobe(m, u), choose_lobe(m, 0)) << lobe << " " << u;
  }
  Material two;
  two.p_diffuse = 0.5;
  two.p_mirror = 0.5;
  EXPECT_FALSE(one_lobe(two));
  EXPECT_EQ(choose_lobe(two, 0.2), Lobe::Diffuse);
  EXPECT_EQ(choose_lobe(two, 0.7), Lobe::Mirror);
}

TEST(PhotonMap, SlabCausticIsTheDirectLightTimesFresnelTransmission) {
  const World world = world_of(kSlabScene);
  PhotonSettings settings;
  settings.count = 400000;
  settings.radius = 0.3;
  settings.threads = 2;
  const PhotonMap map(world, settings);
  ASSERT_GT(map.size(), 100000u);
  // The direct light at a floor point p: pi * I * cos(theta), I = 1. Through the slab both
  // faces transmit 1 - F at normal incidence (near it: the light is 3 units above).
  const double f = std::pow((1.5 - 1) / (1.5 + 1), 2);
  const Vec3 up(0, 1, 0), light(0, 4, 0);
  double ratio = 0;
  const Vec3 points[] = {{0, 0, 0}, {0.3, 0, 0}, {-0.3, 0, 0}, {0, 0, 0.3}, {0, 0, -0.3}};
  for (Vec3 p : points) {
    const double direct = std::numbers::pi * dot(normalize(light - p), up);
    // Many photons, for a precise estimate; the renderer's gather uses kGatherPhotons.
    const Color e = map.estimate(p, up, 8000);
    EXPECT_NEAR(e.g, e.r, 1e-9 + 1e-6 * e.r);
    ratio += e.r / direct / std::size(points);
    // The other side of the floor has no caustic.
    EXPECT_EQ(map.irradiance(p, -up).r, 0);
  }
  std::printf("slab caustic / direct light: %.4f, (1 - F)^2 = %.4f\n", ratio, std::pow(1 - f, 2));
  EXPECT_NEAR(ratio / std::pow(1 - f, 2), 1, 0.03);
  // The renderer's lookup agrees with the estimate, within its noise (50 photons).
  EXPECT_NEAR(map.irradiance(Vec3(0, 0, 0), up).r / (std::numbers::pi * std::pow(1 - f, 2)), 1,
              0.4);
  // Well outside the slab's shadow nothing went through glass.
  EXPECT_EQ(map.estimate(Vec3(3, 0, 3), up).r, 0);
  // With the map on, the slab stops shadow rays; without, they pass it (POV-Ray's shadows).
  const Vec3 floor(0, 1e-6, 0);
  EXPECT_EQ(world.visibility(floor, light, true).r, 0);
  EXPECT_GT(world.visibility(floor, light, false).r, 0.9);
}

// Shadow rays where refractors block them (a path's first diffuse vertex): glass stops the
// light, a filter without refraction tints it, nothing in the way lets it all through, with
// or without a tinting surface elsewhere in the scene (which decides how visibility walks).
TEST(Visibility, RefractorsBlockShadowRaysAndFiltersTintThem) {
  const std::string glass = R"(
    global_settings { assumed_gamma 1.0 }
    camera { location <0, 3, -6> look_at <0, 0, 0> }
    light_source { <0, 10, 0> color rgb 1 }
    plane { y, 0 pigment { color rgb 0.8 } finish { ambient 0 diffuse 1 } }
    sphere { <0, 2, 0>, 0.5 pigment { color rgbf <1, 1, 1, 0.9> } interior { ior 1.5 } }
    sphere { <3, 2, 0>, 0.5 pigment { color rgb 0.5 } }
  )";
  const std::string filter = glass + R"(
    sphere { <-3, 2, 0>, 0.5 pigment { color rgbf <1, 0.5, 1, 0.9> } }
  )";
  const Vec3 light(0, 10, 0);
  for (const std::string& scene : {glass, filter}) {
    const World world = world_of(scene);
    for (const bool block : {true, false}) {
      // Under the glass sphere: stopped where refractors block, tinted where they do not.
      const double under_glass = world.visibility(Vec3(0, 1e-6, 0), light, block).g;
      if (block) {
        EXPECT_EQ(under_glass, 0);
      } else {
        EXPECT_GT(under_glass, 0.5);
      }
      // Under the opaque sphere, a light straight above it: nothing either way.
      EXPECT_EQ(world.visibility(Vec3(3, 1e-6, 0), Vec3(3, 10, 0), block).g, 0);
      // Nothing in the way.
      EXPECT_EQ(world.visibility(Vec3(1.5, 1e-6, 2), light, block).g, 1);
    }
  }
  // Through the filter: its green halved, whether refractors block or not.
  const World world = world_of(filter);
  for (const bool block : {true, false}) {
    const Color seen = world.visibility(Vec3(-3, 1e-6, 0), Vec3(-3, 10, 0), block);
    EXPECT_GT(seen.r, 0.5);
    EXPECT_LT(seen.g, 0.75 * seen.r);
  }
}

// A filter whose colour varies over it tints each shadow ray by the colour where the ray
// crosses it (the walk makes that crossing's hit record for its pigment): a box filtering
// green on its left half and red on its right, a light straight above each half.
TEST(Visibility, APatternedFilterTintsByWhereTheRayCrossesIt) {
  const World world = world_of(R"(
    global_settings { assumed_gamma 1.0 }
    camera { location <0, 3, -6> look_at <0, 0, 0> }
    light_source { <0, 10, 0> color rgb 1 }
    plane { y, 0 pigment { color rgb 0.8 } }
    box { <-2, 2, -1>, <2, 2.5, 1>
      pigment { gradient x color_map { [0 rgbf <1, 0, 1, 1>] [0.5 rgbf <1, 0, 1, 1>]
                                       [0.5 rgbf <0, 1, 1, 1>] [1 rgbf <0, 1, 1, 1>] }
                scale 4 translate <-2, 0, 0> } }
  )");
  for (const bool block : {true, false}) {
    const Color left = world.visibility(Vec3(-1, 1e-6, 0), Vec3(-1, 10, 0), block);
    const Color right = world.visibility(Vec3(1, 1e-6, 0), Vec3(1, 10, 0), block);
    EXPECT_GT(left.r, 0.5);
    EXPECT_EQ(left.g, 0);
    EXPECT_EQ(right.r, 0);
    EXPECT_GT(right.g, 0.5);
  }
}

// A point light over a mirror floor (half reflecting, no diffuse) and a small matte sphere: the
// sphere's underside is lit by the light's mirror image.
const char* kMirrorFloorScene = R"(
  global_settings { assumed_gamma 1.0 }
  camera { location <0, 3, -6> look_at <0, 1, 0> }
  light_source { <0, 1, 0> color rgb 1 }
  plane { y, 0 pigment { color rgb 0 } finish { ambient 0 diffuse 0 reflection 0.5 } }
  sphere { <2, 2, 0>, 0.3 pigment { color rgb 1 } finish { ambient 0 diffuse 1 } }
)";

TEST(PhotonMap, AMirrorPlaneAimsAtTheImagesOfWhatItCanLight) {
  const World world = world_of(kMirrorFloorScene);
  PhotonSettings settings;
  settings.count = 200000;
  settings.radius = 0.08;
  settings.threads = 2;
  const PhotonMap map(world, settings);
  // Aimed at the sphere's mirror image, most photons land on it; shot over the whole sky,
  // under 1 % would (the sphere's image covers 0.6 % of it, seen from the light).
  std::printf("mirror floor: %zu of %lld photons stored\n", map.size(), settings.count);
  EXPECT_GT(map.size(), std::size_t(settings.count / 4));
  // At the sphere's lowest point the image light (0, -1, 0) gives 0.5 * pi * cos.
  const Vec3 p(2, 1.7, 0), down(0, -1, 0), image(0, -1, 0);
  const double expected = 0.5 * std::numbers::pi * dot(normalize(image - p), down);
  const Color e = map.estimate(p, down, 2000);
  std::printf("mirror floor caustic %.4f, expected %.4f\n", e.r, expected);
  EXPECT_NEAR(e.r / expected, 1, 0.1);
}

TEST(PhotonMap, ASurfaceThatPassesOnTooLittleLightMakesNoCaustic) {
  std::string faint = kMirrorFloorScene;
  faint.replace(faint.find("reflection 0.5"), 14, "reflection 0.003");
  EXPECT_FALSE(scene_has_caustics(world_of(faint)));
  EXPECT_TRUE(scene_has_caustics(world_of(kMirrorFloorScene)));
}

TEST(PhotonMap, IdenticalWhateverTheThreads) {
  const World world = world_of(kSlabScene);
  PhotonSettings settings;
  settings.count = 50000;
  settings.seed = 3;
  std::vector<Photon> first;
  for (int threads : {1, 2, 5}) {
    settings.threads = threads;
    const PhotonMap map(world, settings);
    ASSERT_GT(map.size(), 0u);
    if (first.empty()) {
      first = map.photons();
      continue;
    }
    ASSERT_EQ(map.photons().size(), first.size());
    EXPECT_EQ(std::memcmp(map.photons().data(), first.data(), first.size() * sizeof(Photon)), 0)
        << threads << " threads";
  }
  settings.seed = 4;  // another seed: another map
  settings.threads = 1;
  const PhotonMap other(world, settings);
  EXPECT_TRUE(other.photons().size() != first.size() ||
              std::memcmp(other.photons().data(), first.data(), first.size() * sizeof(Photon)) !=
                  0);
}

// The lookup the renderer makes, against a search of every photon: the estimate of the
// nearest photon that arrived on n's side within the widest estimate's disc, if p lies within
// its own disc. Photons cluster, share coordinates (a floor: every y the same), repeat
// exactly (more of one than a leaf holds), arrive from both sides, and one has no position;
// queries fall on photons, on their coordinates and between them. And the density estimate
// the map is built from, against the same search.
TEST(PhotonMap, IrradianceIsTheNearestPhotonsEstimateOnItsSide) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Photon> photons;
  auto add = [&](double x, double y, double z) {
    Photon ph{};
    ph.position[0] = x;
    ph.position[1] = y;
    ph.position[2] = z;
    const float side = u(rng) < 0.8 ? 1.0f : -1.0f;
    ph.normal[1] = side;
    for (float& e : ph.irradiance) e = static_cast<float>(u(rng));
    for (float& e : ph.power) e = static_cast<float>(u(rng));
    ph.reach = static_cast<float>(0.01 + 0.3 * u(rng) * u(rng));
    photons.push_back(ph);
  };
  for (int i = 0; i < 3000; ++i) add(4 * u(rng) - 2, 0, 4 * u(rng) - 2);  // a floor
  for (int i = 0; i < 1500; ++i) {                                        // a tight caustic
    add(0.5 + 0.02 * u(rng), 0, -0.3 + 0.02 * u(rng));
  }
  for (int i = 0; i < 500; ++i) add(u(rng), 0.3 + u(rng), u(rng));  // on a sphere, roughly
  for (int i = 0; i < 200; ++i) photons.push_back(photons[static_cast<std::size_t>(i * 7)]);
  for (int i = 0; i < 40; ++i) photons.push_back(photons[1]);  // more than a leaf, all alike
  photons.push_back(photons[0]);
  photons.back().position[1] = std::numeric_limits<double>::quiet_NaN();
  std::shuffle(photons.begin(), photons.end(), rng);
  const double radius = 0.25;
  const PhotonMap map(photons, radius);

  double reach = 0;
  for (const Photon& ph : photons) reach = std::max(reach, static_cast<double>(ph.reach));
  reach = std::min(reach, radius);
  auto brute_force = [&](Vec3 p, Vec3 n) {
    const Photon* nearest = nullptr;
    double best = reach * reach;
    for (const Photon& ph : photons) {
      const Vec3 d = Vec3(ph.position[0], ph.position[1], ph.position[2]) - p;
      if (dot(d, d) < best && ph.normal[1] * n.y > 0) {
        best = dot(d, d);
        nearest = &ph;
      }
    }
    if (!nearest || best >= static_cast<double>(nearest->reach) * nearest->reach) return Color(0);
    return Color(nearest->irradiance[0], nearest->irradiance[1], nearest->irradiance[2]);
  };
  int lit = 0, queries = 0;
  for (int i = 0; i < 20000; ++i) {
    Vec3 p;
    if (i % 4 == 0) {  // on a photon
      const Photon& ph = photons[static_cast<std::size_t>(i) % photons.size()];
      p = Vec3(ph.position[0], ph.position[1], ph.position[2]);
      if (!std::isfinite(p.y)) continue;
    } else if (i % 4 == 1) {  // in the caustic
      p = Vec3(0.49 + 0.04 * u(rng), 0, -0.31 + 0.04 * u(rng));
    } else {
      p = Vec3(5 * u(rng) - 2.5, i % 4 == 2 ? 0 : 2 * u(rng) - 0.5, 5 * u(rng) - 2.5);
    }
    for (const Vec3 n : {Vec3(0, 1, 0), Vec3(0, -1, 0)}) {
      const Color want = brute_force(p, n), got = map.irradiance(p, n);
      ++queries;
      lit += !want.is_black();
      ASSERT_TRUE(got.r == want.r && got.g == want.g && got.b == want.b)
          << "at (" << p.x << ", " << p.y << ", " << p.z << ") facing " << n.y;
    }
  }
  std::printf("%d of %d lookups lit\n", lit, queries);
  EXPECT_GT(lit, queries / 4);
  EXPECT_LT(lit, queries * 9 / 10);
  EXPECT_EQ(PhotonMap({}, radius).irradiance(Vec3(0, 0, 0), Vec3(0, 1, 0)).r, 0);

  // The density estimate: the k nearest photons on n's side within the radius (all of those
  // within it when there are fewer), cone filtered over the disc out to the k-th, summed
  // nearest first: the same bits as a search of every photon.
  for (int i = 0; i < 600; ++i) {
    const Vec3 p = i % 2 ? Vec3(0.49 + 0.04 * u(rng), 0, -0.31 + 0.04 * u(rng))
                         : Vec3(4 * u(rng) - 2, 0, 4 * u(rng) - 2);
    const Vec3 n(0, i % 3 ? 1 : -1, 0);
    const std::size_t k = i % 4 == 0 ? 1 : i % 4 == 1 ? 5 : kGatherPhotons;
    std::vector<std::pair<double, const Photon*>> near;
    for (const Photon& ph : photons) {
      const Vec3 d = Vec3(ph.position[0], ph.position[1], ph.position[2]) - p;
      if (dot(d, d) < radius * radius && ph.normal[1] * n.y > 0) near.push_back({dot(d, d), &ph});
    }
    std::sort(near.begin(), near.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    Color want(0);
    double want_reach = 0;
    if (!near.empty()) {
      if (near.size() > k) near.resize(k);
      const double r2 = near.size() == k ? near.back().first : radius * radius;
      want_reach = std::sqrt(r2);
      for (const auto& [d2, ph] : near) {
        want += Color(ph->power[0], ph->power[1], ph->power[2]) * (1 - std::sqrt(d2) / want_reach);
      }
      want = want * (3 / (std::numbers::pi * r2));
    }
    double got_reach = -1;
    const Color got = map.estimate(p, n, k, &got_reach);
    ASSERT_TRUE(got.r == want.r && got.g == want.g && got.b == want.b && got_reach == want_reach)
        << "k " << k << " at (" << p.x << ", " << p.z << "): " << got.r << " against " << want.r;
    // The same from whatever radius the search starts at.
    for (const double start : {1e-9, 0.5 * want_reach, 1.25 * want_reach, 3 * radius}) {
      double r = -1;
      const Color c = map.estimate(p, n, k, &r, start);
      ASSERT_TRUE(c.r == want.r && c.g == want.g && c.b == want.b && r == want_reach)
          << "k " << k << " started at " << start;
    }
  }
}

// The caustic map built once and adopted by the other ranks (Engine::build_resource): a rank
// that adopts it renders what a rank that builds its own renders, a rank to which nothing
// came builds its own, and bytes that are no map are refused.
TEST(SharedPhotonMap, AdoptedMapRendersLikeOwnMap) {
  const auto dir = std::filesystem::temp_directory_path() / "builtin_transport_shared";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "slab.pov") << kSlabScene;
  std::ofstream(dir / "plain.pov") << kEmitterScene;
  EngineJob job;
  job.scene = dir / "slab.pov";
  job.width = 24;
  job.height = 16;
  job.options.values["photons"] = OptionValue{20000LL};
  Bucket bucket;
  bucket.rect = {0, 0, 24, 16};
  bucket.sample_end = 4;

  BuiltinEngine own;
  own.prepare(job);
  const std::vector<float> expected = own.render(bucket).pixels;
  ASSERT_EQ(own.resource_names(job), std::vector<std::string>{BuiltinEngine::kCausticMap});
  const std::vector<std::uint8_t> bytes =
      BuiltinEngine().build_resource(BuiltinEngine::kCausticMap, job);
  ASSERT_GT(bytes.size(), sizeof(double) + 1000 * sizeof(Photon));

  Resources shared;
  shared.items[BuiltinEngine::kCausticMap] = bytes;
  BuiltinEngine adopter;
  adopter.prepare(job, shared);
  EXPECT_EQ(adopter.render(bucket).pixels, expected);
  EXPECT_EQ(adopter.features(), own.features());

  BuiltinEngine alone;  // rank 0 had nothing to send
  Resources empty;
  empty.items[BuiltinEngine::kCausticMap] = {};
  alone.prepare(job, empty);
  EXPECT_EQ(alone.render(bucket).pixels, expected);

  BuiltinEngine refused;
  Resources cut;
  cut.items[BuiltinEngine::kCausticMap] = {bytes.begin(), bytes.end() - 1};
  EXPECT_THROW(refused.prepare(job, cut), Error);

  EngineJob plain = job;  // no caustic, nothing to share
  plain.scene = dir / "plain.pov";
  EXPECT_TRUE(BuiltinEngine().build_resource(BuiltinEngine::kCausticMap, plain).empty());
  EXPECT_THROW(BuiltinEngine().build_resource("radiosity", plain), Error);
}

std::vector<std::string> features_of(const std::string& scene, TransportSettings settings = {}) {
  const World world = world_of(scene);
  settings.photons = std::min<long long>(settings.photons, 2000);
  return PathIntegrator(world, settings).features().names();
}

using Names = std::vector<std::string>;

TEST(Features, OnlyWhatTheSceneUses) {
  const std::string camera = "camera { location <0, 1, -4> look_at <0, 0.5, 0> }\n";
  const std::string floor = "plane { y, 0 pigment { color rgb 0.8 } finish { ambient 0 } }\n";
  const std::string ball = "sphere { <0, 0.5, 0>, 0.5 pigment { color rgb 0.5 } }\n";
  const std::string glass =
      "sphere { <0, 0.5, 0>, 0.5 pigment { color rgbt 1 } interior { ior 1.5 } }\n";
  const std::string light = "light_source { <2, 4, -3> color rgb 1 }\n";
  const std::string fill = "light_source { <2, 4, -3> color rgb 1 shadowless }\n";
  if constexpr (!kFullTransport) GTEST_SKIP() << "the stripped build switches nothing on";
  EXPECT_EQ(features_of(camera + floor + ball + light), Names{"transport_shadow_rays"});
  EXPECT_EQ(features_of(camera + floor + ball + fill), Names{});
  EXPECT_EQ(features_of("camera { location <0, 1, -4> look_at <0, 0.5, 0> aperture 0.2 "
                        "focal_point <0, 0.5, 0> }\n" +
                        floor + ball + fill),
            Names{"transport_lens"});
  EXPECT_EQ(features_of(camera + floor + ball +
                        "light_source { <2, 4, -3> color rgb 1 area_light x, z, 3, 3 }\n"),
            (Names{"transport_area_light_sampling", "transport_shadow_rays"}));
  EXPECT_EQ(features_of(camera + floor + glass + light),
            (Names{"transport_shadow_rays", "transport_transmission", "transport_photon_map"}));
  // Glass lit only by a fill light casts no caustic; photons = 0 turns the map off.
  EXPECT_EQ(features_of(camera + floor + glass + fill), Names{"transport_transmission"});
  TransportSettings no_photons;
  no_photons.photons = 0;
  EXPECT_EQ(features_of(camera + floor + glass + light, no_photons),
            (Names{"transport_shadow_rays", "transport_transmission"}));
  // A mirror is enough for a caustic; an ior 1 filter is not.
  EXPECT_EQ(features_of(camera + floor + light +
                        "sphere { 0, 1 pigment { color rgb 1 } finish { reflection 0.9 } }\n"),
            (Names{"transport_shadow_rays", "transport_photon_map"}));
  EXPECT_EQ(features_of(camera + floor + light + "sphere { 0, 1 pigment { color rgbf 0.9 } }\n"),
            (Names{"transport_shadow_rays", "transport_transmission"}));
  // Rough glass and rough metal are sampled through their lobes: no caustic.
  EXPECT_EQ(features_of(camera + floor + light +
                        "sphere { 0, 1 pigment { color rgbf 1 } interior { ior 1.5 } finish { "
                        "specular 1 roughness 0.02 reflection { 0, 1 fresnel } } }\n"
                        "sphere { 2*x, 1 pigment { color rgb 1 } finish { "
                        "specular 1 roughness 0.02 reflection { 1 metallic } } }\n"),
            (Names{"transport_shadow_rays", "transport_transmission", "transport_microfacet"}));
  // Emitters: explicit emission is sampled, the default ambient glow is not.
  EXPECT_EQ(features_of(camera + floor + fill +
                        "sphere { 0, 1 pigment { color rgb 1 } finish { emission 1 } }\n"),
            Names{"transport_emitter_mis"});
  EXPECT_EQ(features_of(camera + fill + "sphere { 0, 1 pigment { color rgb 1 } }\n"), Names{});
  TransportSettings clamped;
  clamped.clamp = 4;
  EXPECT_EQ(features_of(camera + floor + ball + fill, clamped), Names{"transport_clamp"});
  TransportSettings filtered;
  filtered.pixel_filter = 1.5;
  EXPECT_EQ(features_of(camera + floor + ball + fill, filtered), Names{"transport_pixel_filter"});
  // A no_radiosity emitter is not sampled.
  EXPECT_EQ(features_of(camera + floor + fill +
                        "sphere { 0, 1 pigment { color rgb 1 } finish { emission 1 } "
                        "no_radiosity }\n"),
            Names{});
}

// A mirror before an emitting sphere that is no_image no_shadow no_radiosity, over a floor lit
// by one light: the mirror shows the sphere, the camera does not, and the floor gets the
// light's light only (the sphere neither lights it through bounces nor shadows it).
TEST(NoRadiosity, SeenInMirrorsOnlyAndLightingNothing) {
  const std::string base = R"(
    camera { location <0, 1, -4> look_at <0, 1, 0> angle 40 }
    background { color rgb 0 }
    plane { y, 0 pigment { color rgb 0.8 } finish { ambient 0 diffuse 1 } }
    light_source { <0, 6, -2> color rgb 1 }
  )";
  const std::string glow =
      "sphere { <0, 1, -1>, 0.3 pigment { color rgb 1 } finish { ambient 0 diffuse 0 emission 5 "
      "} no_image no_shadow no_radiosity }\n";
  const std::string mirror =
      "box { <-3, 0, 3>, <3, 3, 3.1> pigment { color rgb 0 } finish { ambient 0 diffuse 0 "
      "reflection 1 } }\n";
  TransportSettings settings;
  settings.photons = 0;
  settings.max_depth = 4;
  auto image = [&](const std::string& scene) {
    const World world = world_of(scene);
    const PathIntegrator integrator(world, settings);
    std::vector<double> v;
    for (int y = 0; y < 24; ++y)
      for (int x = 0; x < 32; ++x) {
        double sum = 0;
        for (int s = 0; s < 16; ++s) sum += integrator.sample(x, y, s).average();
        v.push_back(sum / 16);
      }
    return v;
  };
  const std::vector<double> without = image(base), with = image(base + glow);
  const std::vector<double> mirrored = image(base + mirror), glowing = image(base + mirror + glow);
  // Without a mirror the sphere changes nothing, bit for bit.
  EXPECT_EQ(with, without);
  // In the mirror it shows: brighter pixels where it is seen (above the floor's reflection).
  double gained = 0;
  for (std::size_t i = 0; i < mirrored.size(); ++i)
    gained = std::max(gained, glowing[i] - mirrored[i]);
  EXPECT_GT(gained, 1.0);
}

TEST(Clamp, NoSampleAboveIt) {
  const World world = world_of(kEmitterScene);
  TransportSettings settings;
  settings.max_depth = 3;
  const PathIntegrator free(world, settings);
  settings.clamp = 0.5;
  const PathIntegrator clamped(world, settings);
  double peak_free = 0, peak_clamped = 0;
  for (int y = 0; y < 24; y += 2) {
    for (int x = 0; x < 32; x += 2) {
      for (int s = 0; s < 8; ++s) {
        const Color a = free.sample(x, y, s), b = clamped.sample(x, y, s);
        peak_free = std::max(peak_free, a.max());
        peak_clamped = std::max(peak_clamped, b.max());
        // A clamped sample is the free one scaled down, hue kept.
        if (a.max() <= 0.5) {
          EXPECT_EQ(a.r, b.r);
        } else {
          EXPECT_NEAR(b.max(), 0.5, 1e-12);
          EXPECT_NEAR(b.r / b.max(), a.r / a.max(), 1e-9);
        }
      }
    }
  }
  EXPECT_GT(peak_free, 0.5);  // the scene has samples to clamp
  EXPECT_LE(peak_clamped, 0.5 + 1e-12);
}

// The engine's own check (a job built by a program) and the job file's.
std::string prepare_error(const std::string& key, OptionValue value) {
  const auto dir = std::filesystem::temp_directory_path() / "builtin_transport_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "s.pov") << "sphere { 0, 1 pigment { color rgb 1 } }\n";
  EngineJob job;
  job.scene = dir / "s.pov";
  job.width = 8;
  job.height = 8;
  job.options.values[key] = value;
  BuiltinEngine engine;
  try {
    engine.prepare(job);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

std::string job_error(const std::string& line) {
  const auto dir = std::filesystem::temp_directory_path() / "builtin_transport_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "s.pov") << "sphere { 0, 1 pigment { color rgb 1 } }\n";
  std::ofstream(dir / "job.toml") << "scene = \"s.pov\"\n[builtin]\n" << line << "\n";
  try {
    load_job(dir / "job.toml", {});
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(TransportKeys, BadValuesAreNamed) {
  std::string e = prepare_error("photons", -5LL);
  EXPECT_NE(e.find("'photons'"), std::string::npos) << e;
  EXPECT_NE(e.find("-5"), std::string::npos) << e;
  e = prepare_error("photon_radius", -0.5);
  EXPECT_NE(e.find("'photon_radius'"), std::string::npos) << e;
  e = prepare_error("clamp", std::string("sometimes"));
  EXPECT_NE(e.find("'clamp'"), std::string::npos) << e;
  EXPECT_NE(e.find("sometimes"), std::string::npos) << e;
  e = prepare_error("clamp", -1.0);
  EXPECT_NE(e.find("'clamp'"), std::string::npos) << e;
  EXPECT_EQ(prepare_error("clamp", std::string("off")), "(no error)");
  EXPECT_EQ(prepare_error("clamp", 10.0), "(no error)");
  e = prepare_error("pixel_filter", 20.0);
  EXPECT_NE(e.find("'pixel_filter'"), std::string::npos) << e;
  EXPECT_NE(e.find("20"), std::string::npos) << e;
  EXPECT_EQ(prepare_error("pixel_filter", 1.5), "(no error)");

  e = job_error("photons = -1");
  EXPECT_NE(e.find("job.toml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("photons"), std::string::npos) << e;
  e = job_error("photon_radius = \"wide\"");
  EXPECT_NE(e.find("photon_radius"), std::string::npos) << e;
  e = job_error("clamp = 0");
  EXPECT_NE(e.find("clamp"), std::string::npos) << e;
  EXPECT_NE(e.find("off"), std::string::npos) << e;
  EXPECT_EQ(job_error("clamp = \"off\""), "(no error)");
  EXPECT_EQ(job_error("photons = 0"), "(no error)");
  e = job_error("pixel_filter = -1");
  EXPECT_NE(e.find("job.toml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("pixel_filter"), std::string::npos) << e;
}

}  // namespace
}  // namespace dispatcher::builtin
