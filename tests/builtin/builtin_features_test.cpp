// POV-Ray features of the built-in engine beyond its first subset: image maps laid by POV-Ray's
// map types (planar, spherical, cylindrical, torus), bump maps (the heights of an image's grey
// or palette index tilting the normal as POV-Ray's bump_map does), spiral2, crackle's metric
// and offset, irid, number_of_waves, hf_gray_16 and parallel lights; with the refusals of
// what stays outside.
#include "adapters/builtin/render/image_map.h"
#include "adapters/builtin/render/patterns.h"
#include "adapters/builtin/render/world.h"
#include "adapters/builtin/sdl/parser.h"
#include "parse_helpers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

namespace dispatcher::builtin {
namespace {

// An 8x4 image whose grey rises by 1/3 per column from the left (columns 4 to 7 repeat it).
std::shared_ptr<ImageMap> ramp_image() {
  auto img = std::make_shared<ImageMap>();
  img->width = 8;
  img->height = 4;
  img->rgba.resize(8 * 4 * 4);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 8; ++x)
      for (int c = 0; c < 4; ++c)
        img->rgba[(y * 8 + x) * 4 + c] = c == 3 ? 1.0f : static_cast<float>((x % 4) / 3.0);
  return img;
}

Pigment image_pattern(int map_type, bool once = false) {
  Pigment pg;
  pg.pattern = Pigment::Pattern::ImageMap;
  pg.image = ramp_image();
  pg.map_type = map_type;
  pg.once = once;
  return pg;
}

TEST(BuiltinImageMaps, MapTypesPlaceThePointOnTheImageAsPovRayDoes) {
  double x = -1, y = -1;
  // Planar: x across, y up; rows are counted from the top.
  ASSERT_TRUE(image_place(image_pattern(0), Vec3(0.25, 0.25, 7), x, y));
  EXPECT_NEAR(x, 2, 1e-9);
  EXPECT_NEAR(y, 3, 1e-9);
  EXPECT_FALSE(image_place(image_pattern(0, true), Vec3(1.5, 0.5, 0), x, y));
  // Spherical: the angle about y from +x towards +z across, the latitude up; the point's
  // distance from the centre does not count.
  ASSERT_TRUE(image_place(image_pattern(1), Vec3(0, 0, -2), x, y));
  EXPECT_NEAR(x, 6, 1e-9);  // three quarters of a turn
  EXPECT_NEAR(y, 2, 1e-9);  // the equator
  ASSERT_TRUE(image_place(image_pattern(1), Vec3(1, 1, 0), x, y));
  EXPECT_NEAR(x, 0, 1e-9);
  EXPECT_NEAR(y, 1, 1e-9);  // 45 degrees north: a quarter from the top
  EXPECT_FALSE(image_place(image_pattern(1), Vec3(0, 0, 0), x, y));
  // Cylindrical: the angle about y across, one copy from y = 0 to 1 up it.
  ASSERT_TRUE(image_place(image_pattern(2), Vec3(0, 0.25, 3), x, y));
  EXPECT_NEAR(x, 2, 1e-9);
  EXPECT_NEAR(y, 3, 1e-9);
  EXPECT_FALSE(image_place(image_pattern(2, true), Vec3(1, 1.5, 0), x, y));
  ASSERT_TRUE(image_place(image_pattern(2), Vec3(1, 1.5, 0), x, y));  // repeated
  EXPECT_NEAR(y, 2, 1e-9);
  // Torus of major radius 1: the angle about y across, the angle about the tube up from its
  // inner edge (the outer edge half way, the top three quarters of the way).
  ASSERT_TRUE(image_place(image_pattern(5), Vec3(2, 0, 0), x, y));
  EXPECT_NEAR(x, 0, 1e-9);
  EXPECT_NEAR(y, 2, 1e-9);
  ASSERT_TRUE(image_place(image_pattern(5), Vec3(0, 0.5, 1), x, y));
  EXPECT_NEAR(x, 2, 1e-9);
  EXPECT_NEAR(y, 1, 1e-9);
}

TEST(BuiltinImageMaps, BumpMapTiltsTheNormalByTheImagesHeights) {
  Normal n;
  n.pattern = image_pattern(0);
  n.amount = 1.5;
  // Heights rise by amount/3 per pixel along +x: the triangle of POV-Ray's bump map, (0, h1, 0),
  // (-1, h2, 1), (1, h3, 1), has the normal (-amount/3, 1, 0), taken in the frame whose y is
  // the surface normal (-z here) and whose x is that normal crossed with +y (+x): the normal
  // leans away from the brighter side.
  const Vec3 tilted = perturbed_normal(n, Transform(), Vec3(0.3, 0.6, 0), Vec3(0, 0, -1));
  const Vec3 want = normalize(Vec3(-0.5, 0, -1));
  // (The texels are floats: their thirds are good to 1e-8.)
  EXPECT_NEAR(tilted.x, want.x, 1e-7);
  EXPECT_NEAR(tilted.y, want.y, 1e-7);
  EXPECT_NEAR(tilted.z, want.z, 1e-7);
  // use_index: a palette image's indices are the heights (here the column, 0 to 3).
  auto indices = std::make_shared<std::vector<int>>(8 * 4);
  for (int i = 0; i < 8 * 4; ++i) (*indices)[i] = (i % 8) % 4;
  n.palette_indices = indices;
  n.amount = 0.5;
  const Vec3 by_index = perturbed_normal(n, Transform(), Vec3(0.3, 0.6, 0), Vec3(0, 0, -1));
  EXPECT_NEAR(by_index.x, want.x, 1e-12);
  EXPECT_NEAR(by_index.z, want.z, 1e-12);
  // A flat image leaves the normal as it was; off a `once` image the normal is untouched.
  n.amount = 0;
  const Vec3 flat = perturbed_normal(n, Transform(), Vec3(0.3, 0.6, 0), Vec3(0, 0, -1));
  EXPECT_NEAR(flat.z, -1, 1e-12);
  n.amount = 1;
  n.pattern.once = true;
  const Vec3 off = perturbed_normal(n, Transform(), Vec3(1.3, 0.6, 0), Vec3(0.6, 0, -0.8));
  EXPECT_EQ(off.x, 0.6);
  EXPECT_EQ(off.z, -0.8);
}

const std::string kInclude = "/usr/share/povray-3.7/include/";

TEST(BuiltinImageMaps, ImageAndBumpMapsAreRead) {
  if (!std::filesystem::exists(kInclude + "test.png")) GTEST_SKIP() << "povray-includes";
  Parser p;
  const Scene s = p.parse_string(
      "sphere { 0, 1 pigment { image_map { png \"test.png\" map_type 1 interpolate 2 use_color "
      "} } }\n"
      "sphere { 0, 1 pigment { rgb 1 } normal { bump_map { png \"test.png\" map_type 2 once "
      "bump_size 3 use_index } scale 2 } }\n"
      "sphere { 0, 1 normal { bump_map { \"bumpmap_.png\" interpolate 4 } bump_size 0.7 } }\n",
      "scene.pov");
  ASSERT_EQ(s.objects.size(), 3u);
  const Pigment& spherical = s.objects[0].texture->pigment;
  EXPECT_EQ(spherical.pattern, Pigment::Pattern::ImageMap);
  EXPECT_EQ(spherical.map_type, 1);
  EXPECT_EQ(spherical.interpolate, 2);
  const Normal& bump = *s.objects[1].texture->normal;
  EXPECT_EQ(bump.pattern.pattern, Pigment::Pattern::ImageMap);
  EXPECT_EQ(bump.pattern.map_type, 2);
  EXPECT_TRUE(bump.pattern.once);
  EXPECT_EQ(bump.amount, 3);
  EXPECT_NEAR(bump.pattern.transform.fwd.m[0][0], 2, 1e-12);
  // test.png is a 4-bit palette image: use_index reads its 16 indices.
  ASSERT_TRUE(bump.palette_indices);
  EXPECT_EQ(bump.palette_indices->size(), 320u * 200u);
  int highest = 0;
  for (int i : *bump.palette_indices) highest = std::max(highest, i);
  EXPECT_GT(highest, 0);
  EXPECT_LT(highest, 16);
  const Normal& grey = *s.objects[2].texture->normal;
  EXPECT_FALSE(grey.palette_indices);  // use_color, the default
  EXPECT_EQ(grey.pattern.interpolate, 4);
  EXPECT_EQ(grey.amount, 0.7);
}

TEST(BuiltinImageMaps, WhatStaysOutsideIsRefusedWithItsPlace) {
  if (!std::filesystem::exists(kInclude + "test.png")) GTEST_SKIP() << "povray-includes";
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { image_map { png \"test.png\" map_type 3 } } }"),
            "scene.pov:1:61: 'map_type 3' is not one of POV-Ray 3.7's image map types (0 "
            "planar, 1 spherical, 2 cylindrical, 5 torus)");
  EXPECT_EQ(parse_error("sphere { 0, 1 normal { bump_map { png \"test.png\" gamma 2 } } }"),
            "scene.pov:1:50: 'gamma' in a bump_map is outside the built-in engine's subset (try "
            "--engine povray)");
  EXPECT_EQ(parse_error("sphere { 0, 1 normal { bump_map { png \"test.png\" filter all 1 } } }"),
            "scene.pov:1:50: 'filter' cannot appear in 'bump_map'");
  EXPECT_EQ(parse_error("sphere { 0, 1 normal { uv_mapping bump_map { png \"test.png\" } } }"),
            "scene.pov:1:15: a uv-mapped bump_map is outside the built-in engine's subset (try "
            "--engine povray)");
}

Pigment pattern_of(const std::string& pigment_body) {
  Parser p;
  const Scene s = p.parse_string("sphere { 0, 1 pigment { " + pigment_body + " } }", "scene.pov");
  return s.objects.at(0).texture->pigment;
}

TEST(BuiltinImageMaps, Spiral2CrackleMetricsAndWaveCounts) {
  // spiral2: the triangle waves of r and of spiral1's value (z + r + arms * the angle from -y
  // over 2 pi), summed; the triangle wave by default.
  const Vec3 q(0.1, 0, 0);  // r 0.1, a quarter turn from -y: spiral1 reads 0.35 with one arm
  EXPECT_NEAR(pattern_value(pattern_of("spiral2 1 ramp_wave"), q), 0.2 + 0.7, 1e-9);
  EXPECT_NEAR(pattern_value(pattern_of("spiral2 1"), q), 0.2, 1e-9);
  EXPECT_NEAR(pattern_value(pattern_of("spiral2 2 ramp_wave"), q), 0.2 + 2 * 0.4, 1e-4);
  // crackle's metric: the nearest point in the L1 metric is no nearer than in Euclid's, nor
  // that one nearer than in L4; an offset adds in the metric (Euclid's: sqrt(d^2 + o^2)).
  for (const Vec3 p : {Vec3(0.3, 0.7, 0.1), Vec3(4.2, -1.3, 2.9), Vec3(-7.5, 3.3, 0.05)}) {
    const double d1 = pattern_value(pattern_of("crackle form <1, 0, 0> metric 1"), p);
    const double d2 = pattern_value(pattern_of("crackle form <1, 0, 0>"), p);
    const double d4 = pattern_value(pattern_of("crackle form <1, 0, 0> metric 4"), p);
    EXPECT_GE(d1, d2);
    EXPECT_GE(d2, d4);
    EXPECT_EQ(d2, pattern_value(pattern_of("crackle form <1, 0, 0> metric 2"), p));
    EXPECT_NEAR(pattern_value(pattern_of("crackle form <1, 0, 0> offset 0.5"), p),
                std::sqrt(d2 * d2 + 0.25), 1e-9);
  }
  // number_of_waves: the wave sources of the waves and ripples patterns after it.
  Parser p;
  const Scene s = p.parse_string(
      "global_settings { number_of_waves 3 hf_gray_16 hf_gray_16 off }\n"
      "sphere { 0, 1 pigment { waves } normal { ripples 0.5 } }\n",
      "scene.pov");
  EXPECT_EQ(s.objects.at(0).texture->pigment.wave_sources, 3);
  EXPECT_EQ(s.objects.at(0).texture->normal->pattern.wave_sources, 3);
  EXPECT_EQ(pattern_of("waves").wave_sources, 10);
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { waves } }\n"
                        "global_settings { number_of_waves 4 }"),
            "scene.pov:2:35: 'number_of_waves 4' after a 'waves' pattern made with 10 waves (at "
            "scene.pov:1:25); it holds for the whole scene, so give it before the first waves "
            "or ripples pattern");
  EXPECT_EQ(parse_error("global_settings { number_of_waves 0 }"),
            "scene.pov:1:35: 'number_of_waves' must be from 1 to 1000");
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { crackle metric 0 } }"),
            "scene.pov:1:40: a crackle 'metric' must be above 0 (and at most 100)");
}

TEST(BuiltinImageMaps, IridIsRead) {
  Parser p;
  const Scene s = p.parse_string(
      "global_settings { irid_wavelength rgb <0.3, 0.2, 0.1> }\n"
      "sphere { 0, 1 finish { irid { 0.4 thickness 0.2 turbulence 0.7 } } }\n"
      "sphere { 0, 1 finish { irid { 0.25 } } }\n",
      "scene.pov");
  const Finish& f = s.objects.at(0).texture->finish;
  EXPECT_EQ(f.irid, 0.4);
  EXPECT_EQ(f.irid_thickness, 0.2);
  EXPECT_EQ(f.irid_turbulence, 0.7);
  EXPECT_EQ(s.objects.at(1).texture->finish.irid_thickness, 0);
  EXPECT_NEAR(s.globals.irid_wavelength.g, 0.2, 1e-12);
  EXPECT_EQ(parse_error("sphere { 0, 1 finish { irid { 0.4 thickness 1 phong 2 } } }"),
            "scene.pov:1:47: 'phong' cannot appear in 'irid'");
  EXPECT_EQ(parse_error("global_settings { irid_wavelength 0 }"),
            "scene.pov:1:35: 'irid_wavelength' must be positive");
}

// A parallel light's rays all run along point_at - position: the direction to the light is
// the same everywhere, and a shadow ray ends on the plane through the position across them
// (beyond that plane nothing can shadow the point).
TEST(BuiltinLights, ParallelLightsShineAlongOneDirection) {
  Light l;
  l.parallel = true;
  l.position = Vec3(4, 10, 0);
  l.direction = Vec3(0, -1, 0);
  double dist = 0;
  const Vec3 to = l.toward(Vec3(3, 2, 1), dist);
  EXPECT_EQ(to.y, 1);
  EXPECT_EQ(to.x, 0);
  EXPECT_EQ(dist, 8);
  const Vec3 end = l.shadow_target(Vec3(3, 2, 1));
  EXPECT_EQ(end.x, 3);
  EXPECT_EQ(end.y, 10);
  EXPECT_EQ(end.z, 1);
  l.toward(Vec3(0, 12, 0), dist);
  EXPECT_EQ(dist, -2);
  EXPECT_EQ(l.shadow_target(Vec3(0, 12, 0)).y, 12);
  // A point light: towards its position.
  l.parallel = false;
  const Vec3 p = l.toward(Vec3(4, 7, 4), dist);
  EXPECT_NEAR(dist, 5, 1e-12);
  EXPECT_NEAR(p.y, 0.6, 1e-12);
  EXPECT_NEAR(p.z, -0.8, 1e-12);
  EXPECT_EQ(l.shadow_target(Vec3(1, 2, 3)).y, 10);
}

// POV-Ray's Attenuate_Light: 1 for a light with neither a cone nor fading, the cone's
// cos^tightness for a spotlight, 2 / (1 + (d / fade_distance)^fade_power) for fading, and no
// fading unless both fade values are set.
TEST(BuiltinLights, AttenuationIsTheConeTimesTheFading) {
  Light l;
  const Vec3 down(0, -1, 0);
  EXPECT_EQ(l.attenuation(Vec3(0, 1, 0), 7), 1);
  l.fade_power = 2;  // without a distance: no fading
  EXPECT_EQ(l.attenuation(Vec3(0, 1, 0), 7), 1);
  l.fade_distance = 2;
  EXPECT_DOUBLE_EQ(l.attenuation(Vec3(0, 1, 0), 4), 2 / (1 + 4.0));
  l.fade_power = 0;  // without a power: none either
  EXPECT_EQ(l.attenuation(Vec3(0, 1, 0), 4), 1);
  l.spotlight = true;
  l.direction = down;  // shining down: the lit point sees the light above it
  l.tightness = 3;
  l.cos_radius = 0;  // no falloff band
  const Vec3 slant = normalize(Vec3(1, 1, 0));
  EXPECT_DOUBLE_EQ(l.attenuation(slant, 4), std::pow(std::sqrt(0.5), 3));
  EXPECT_EQ(l.attenuation(Vec3(0, -1, 0), 4), 0);  // behind the spotlight
  l.fade_power = 2;
  EXPECT_DOUBLE_EQ(l.attenuation(slant, 4), std::pow(std::sqrt(0.5), 3) * (2 / (1 + 4.0)));
}

}  // namespace
}  // namespace dispatcher::builtin
