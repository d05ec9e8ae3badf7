// The built-in engine's patterns: POV-Ray's closed-form patterns (leopard, radial, onion,
// gradient with waves, frequency and phase) give POV-Ray's values; the noise patterns are
// smooth, deterministic and spread over [0, 1]; pigment_map blends pigments; turbulence
// moves the point; a `normal { }` tilts the shading normal along its pattern's slope; and the
// parser reads all of it, with refusals for what stays outside.
#include "adapters/builtin/render/patterns.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/engine.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace dispatcher::builtin {
namespace {

Pigment pattern_of(const std::string& pigment_body) {
  Parser p;
  const Scene s = p.parse_string("sphere { 0, 1 pigment { " + pigment_body + " } }", "scene.pov");
  return s.objects.at(0).texture->pigment;
}

std::string parse_error(const std::string& text) {
  try {
    Parser p;
    p.parse_string(text, "scene.pov");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(BuiltinPatterns, ClosedFormPatternsHavePovRaysValues) {
  const Pigment leopard = pattern_of("leopard");
  const Vec3 q(0.3, 1.1, -0.4);
  const double l = (std::sin(q.x) + std::sin(q.y) + std::sin(q.z)) / 3;
  EXPECT_NEAR(pattern_value(leopard, q), l * l, 1e-12);

  const Pigment onion = pattern_of("onion");
  EXPECT_NEAR(pattern_value(onion, Vec3(0.3, 0.4, 0)), 0.5, 1e-12);
  EXPECT_NEAR(pattern_value(onion, Vec3(0, 1.25, 0)), 0.25, 1e-4);  // wraps: fmod 1.00001

  // radial turns about y: 0 at +x, 0.25 at -z, 0.5 at -x, 0.75 at +z (POV-Ray's documentation).
  const Pigment radial = pattern_of("radial");
  EXPECT_NEAR(pattern_value(radial, Vec3(1, 0, 0)), 0, 1e-9);
  EXPECT_NEAR(pattern_value(radial, Vec3(0, 0, -1)), 0.25, 1e-9);
  EXPECT_NEAR(pattern_value(radial, Vec3(-1, 0, 0)), 0.5, 1e-9);
  EXPECT_NEAR(pattern_value(radial, Vec3(0, 0, 1)), 0.75, 1e-9);

  // spiral1 N: z + r + N * (the angle from -y) / 2pi, measured from POV-Ray's images; the
  // triangle wave by default.
  const Pigment spiral = pattern_of("spiral1 3 ramp_wave");
  EXPECT_NEAR(pattern_value(spiral, Vec3(0.1, 0, 0)), 0.85, 1e-9);
  EXPECT_NEAR(pattern_value(spiral, Vec3(0, 0.5, 0.25)), 0.25, 1e-4);  // 2.25, wrapped
  EXPECT_EQ(pattern_of("spiral1 2").wave, Wave::Triangle);

  // gradient: only the direction counts.
  EXPECT_NEAR(pattern_value(pattern_of("gradient 2*x"), Vec3(0.3, 0, 0)), 0.3, 1e-12);

  // frequency and phase, then the wave.
  const Pigment g = pattern_of("gradient x frequency 2 phase 0.1 triangle_wave");
  EXPECT_NEAR(pattern_value(g, Vec3(0.1, 0, 0)), 2 * 0.3, 1e-9);
  EXPECT_NEAR(pattern_value(g, Vec3(0.4, 0, 0)), 2 - 2 * 0.9, 1e-9);
  const Pigment marble = pattern_of("marble");  // triangle wave by default
  EXPECT_EQ(marble.wave, Wave::Triangle);
  EXPECT_NEAR(pattern_value(marble, Vec3(0.75, 0, 0)), 0.5, 1e-9);
}

TEST(BuiltinPatterns, NoisePatternsAreSmoothDeterministicAndSpread) {
  for (const char* name :
       {"bozo", "granite", "agate", "wrinkles", "crackle", "ripples", "waves", "dents"}) {
    const Pigment pg = pattern_of(name);
    double lo = 1, hi = 0, sum = 0, jump = 0;
    const int n = 4000;
    for (int i = 0; i < n; ++i) {
      const Vec3 p(0.37 * i, 0.011 * i - 3, std::sin(0.1 * i) * 5);
      const double v = pattern_value(pg, p);
      ASSERT_TRUE(v >= 0 && v <= 1.00001) << name << " " << v;
      EXPECT_EQ(v, pattern_value(pg, p)) << name;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
      sum += v;
      jump = std::max(jump, std::abs(pattern_value(pg, p + Vec3(1e-6, 0, 0)) - v));
    }
    EXPECT_GT(hi - lo, 0.3) << name << ": values spread over [0, 1]";
    EXPECT_LT(jump, 1e-3) << name << ": continuous";
    std::printf("  %-9s min %.3f max %.3f mean %.3f\n", name, lo, hi, sum / n);
  }
}

TEST(BuiltinPatterns, ColorAndPigmentMapsAndTurbulence) {
  const ColorSpace space;
  const Pigment cm = pattern_of("gradient x color_map { [0 rgb <1,0,0>] [1 rgb <0,0,1>] }");
  const RGBFT c = evaluate_pigment(cm, Vec3(0.25, 0, 0), space);
  EXPECT_NEAR(c.rgb.r, 0.75, 1e-9);
  EXPECT_NEAR(c.rgb.b, 0.25, 1e-9);

  const Pigment pm = pattern_of(
      "gradient x pigment_map { [0 rgb 1] [0.5 checker rgb 0 rgb 1 scale 10] [1 rgbt <0,1,0,1>] }");
  ASSERT_EQ(pm.pigment_map.size(), 3u);
  EXPECT_EQ(pm.pigment_map[1].pigment.pattern, Pigment::Pattern::Checker);
  const RGBFT m = evaluate_pigment(pm, Vec3(0.75, 0.5, 0.5), space);  // between the last two
  EXPECT_NEAR(m.transmit, 0.5, 1e-9);
  EXPECT_NEAR(m.rgb.g, 0.5 + 0.5 * 0, 1e-9);  // checker cell 0 is black at this point
  EXPECT_FALSE(pigment_is_opaque(pm));

  const Pigment plain = pattern_of("bozo");
  const Pigment turb = pattern_of("bozo turbulence 0.8 octaves 3 omega 0.6 lambda 2.5");
  EXPECT_EQ(turb.octaves, 3);
  EXPECT_DOUBLE_EQ(turb.turbulence.y, 0.8);
  int differ = 0;
  for (int i = 0; i < 100; ++i) {
    const Vec3 p(0.13 * i, 0.7, -0.21 * i);
    differ += std::abs(pattern_value(plain, p) - pattern_value(turb, p)) > 1e-6;
  }
  EXPECT_GT(differ, 90);
  const Pigment warped = pattern_of("bozo warp { turbulence 0.8 octaves 3 omega 0.6 lambda 2.5 }");
  EXPECT_EQ(pattern_value(warped, Vec3(0.3, 0.2, 0.1)), pattern_value(turb, Vec3(0.3, 0.2, 0.1)));
}

TEST(BuiltinPatterns, ColorMapOldRangeSyntax) {
  // POV-Ray's woodbox.pov: [0.0, 0.5 colour A colour B] is two entries.
  const Pigment pg = pattern_of(
      "wood color_map { [0.0, 0.5 color rgb <1,0,0> color rgb <0,1,0>] [0.5 1.0 rgb 0 rgb 1] }");
  ASSERT_EQ(pg.color_map.size(), 4u);
  EXPECT_DOUBLE_EQ(pg.color_map[1].value, 0.5);
  EXPECT_DOUBLE_EQ(pg.color_map[1].colour.rgb.g, 1);
  EXPECT_DOUBLE_EQ(pg.color_map[3].value, 1.0);
  EXPECT_DOUBLE_EQ(pg.color_map[3].colour.rgb.b, 1);
}

TEST(BuiltinPatterns, NormalTiltsAlongThePatternSlope) {
  Parser p;
  const Scene s = p.parse_string(
      "#declare N = normal { gradient x 0.5 }\n"
      "plane { y, 0 normal { N scale 2 } }\n"
      "sphere { 0, 1 texture { normal { bumps 0.4 scale 0.2 } } }\n",
      "scene.pov");
  ASSERT_EQ(s.objects.size(), 2u);
  const Normal& n = *s.objects[0].texture->normal;
  EXPECT_DOUBLE_EQ(n.amount, 0.5);
  // gradient x: the value rises by 1 per unit of pattern space; the normal tilts to -x by
  // amount 0.5 times the slope scale 0.15, in pattern space, so scaling the pattern by 2
  // changes where the creases are, not how steep the slope is.
  const Vec3 up(0, 1, 0);
  const Vec3 tilted = perturbed_normal(n, n.pattern.transform, Vec3(0.3, 0, 0), up);
  EXPECT_NEAR(length(tilted), 1, 1e-12);
  EXPECT_NEAR(tilted.x / tilted.y, -0.5 * 0.15, 1e-6);
  EXPECT_NEAR(tilted.z, 0, 1e-12);
  const Normal& b = *s.objects[1].texture->normal;
  EXPECT_DOUBLE_EQ(b.amount, 0.4);
  EXPECT_EQ(b.pattern.pattern, Pigment::Pattern::Bozo);
  Normal flat = b;
  flat.amount = 0;
  const Vec3 same = perturbed_normal(flat, b.pattern.transform, Vec3(0.3, 0.8, 0.1), up);
  EXPECT_EQ(same.y, 1);
}

TEST(BuiltinPatterns, WhatStaysOutsideIsRefusedWithItsPlace) {
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { bozo warp { repeat x } } }"),
            "scene.pov:1:37: 'warp { repeat }' is outside the built-in engine's subset (try "
            "--engine povray) (the subset has the turbulence warp)");
  EXPECT_EQ(
      parse_error("sphere { 0, 1 pigment { hexagon } }"),
      "scene.pov:1:25: 'hexagon' is outside the built-in engine's subset (try --engine povray)");
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { rgb 1 color_map { [0 rgb 0] } } }"),
            "scene.pov:1:31: 'color_map' needs a pattern before it (gradient, bozo, marble, ...)");
  EXPECT_EQ(
      parse_error("sphere { 0, 1 normal { bumps slope_map { [0 <0, 1>] } } }"),
      "scene.pov:1:30: 'slope_map' is outside the built-in engine's subset (try --engine povray)");
  EXPECT_EQ(
      parse_error("sphere { 0, 1 pigment { crackle metric 1 } }"),
      "scene.pov:1:40: a crackle 'metric' other than 2 is outside the built-in engine's subset "
      "(try --engine povray)");
}

}  // namespace
}  // namespace dispatcher::builtin
