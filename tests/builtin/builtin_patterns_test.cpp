// The built-in engine's patterns: POV-Ray's closed-form patterns (leopard, radial, onion,
// gradient with waves, frequency and phase) give POV-Ray's values; the noise patterns are
// smooth, deterministic and spread over [0, 1]; pigment_map blends pigments; turbulence
// moves the point; a `normal { }` tilts the shading normal along its pattern's slope; and the
// parser reads all of it, with refusals for what stays outside.
#include "adapters/builtin/render/patterns.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/engine.h"
#include "parse_helpers.h"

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

TEST(BuiltinPatterns, ClosedFormPatternsHavePovRaysValues) {
  const Pigment leopard = pattern_of("leopard");
  const Vec3 q(0.3, 1.1, -0.4);
  const double l = (std::sin(q.x) + std::sin(q.y) + std::sin(q.z)) / 3;
  EXPECT_NEAR(pattern_value(leopard, q), l * l, 1e-12);

  const Pigment onion = pattern_of("onion");
  EXPECT_NEAR(pattern_value(onion, Vec3(0.3, 0.4, 0)), 0.5, 1e-12);
  EXPECT_EQ(pattern_value(onion, Vec3(0, 1, 0)), 0);  // wraps at 1 itself, as POV-Ray's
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
  // amount 0.5 times POV-Ray's measured lean of 2/15 per unit of slope, in pattern space, so
  // scaling the pattern by 2 changes where the creases are, not how steep the slope is.
  const Vec3 up(0, 1, 0);
  const Vec3 tilted = perturbed_normal(n, n.pattern.transform, Vec3(0.3, 0, 0), up);
  EXPECT_NEAR(length(tilted), 1, 1e-12);
  EXPECT_NEAR(tilted.x / tilted.y, -0.5 * 2 / 15, 1e-6);
  EXPECT_NEAR(tilted.z, 0, 1e-12);
  const Normal& b = *s.objects[1].texture->normal;
  EXPECT_DOUBLE_EQ(b.amount, 0.4);
  EXPECT_EQ(b.pattern.pattern, Pigment::Pattern::Bozo);
  Normal flat = b;
  flat.amount = 0;
  const Vec3 same = perturbed_normal(flat, b.pattern.transform, Vec3(0.3, 0.8, 0.1), up);
  EXPECT_EQ(same.y, 1);
}

// brick, hexagon, quilted, mandel and julia: the values POV-Ray 3.7 gives (measured on its
// renders of these patterns to 16-bit precision: the layouts and formulas below reproduce
// every pixel).
TEST(BuiltinPatterns, BrickHexagonQuiltedAndFractalsHavePovRaysValues) {
  // brick: rows 3 high, mortar 0.5 at the top of each; even rows have their joints at
  // x = 8k (mortar [8k - 0.5, 8k)) and z = 4.5k + 2.25, odd rows at x = 8k + 4 and z = 4.5k.
  const Pigment brick = pattern_of("brick rgb 0, rgb 1");
  ASSERT_EQ(brick.pattern, Pigment::Pattern::Brick);
  EXPECT_EQ(brick.brick_size.x, 8);
  EXPECT_EQ(brick.mortar, 0.5);
  auto at = [&](const Pigment& pg, Vec3 p) { return list_index(pg, p); };
  EXPECT_EQ(at(brick, {1, 1, 1}), 1u);
  EXPECT_EQ(at(brick, {1, 2.75, 1}), 0u);  // the mortar over row 0
  EXPECT_EQ(at(brick, {7.75, 1, 1}), 0u);  // a joint of row 0 along x
  EXPECT_EQ(at(brick, {3.75, 1, 1}), 1u);  // not one of row 0...
  EXPECT_EQ(at(brick, {3.75, 4, 1}), 0u);  // ...but of row 1
  EXPECT_EQ(at(brick, {1, 1, 2}), 0u);     // row 0's joint along z: [1.75, 2.25)
  EXPECT_EQ(at(brick, {1, 4, 2}), 1u);
  EXPECT_EQ(at(brick, {1, 4, 4.25}), 0u);  // row 1's: [4, 4.5)
  const Pigment small = pattern_of("brick rgb 0, rgb 1 brick_size 1 mortar 0.1");
  EXPECT_EQ(small.brick_size.y, 1);
  EXPECT_EQ(at(small, {0.5, 0.95, 0.2}), 0u);
  EXPECT_EQ(at(small, {0.5, 0.85, 0.2}), 1u);
  // Each joint is closed and ends 1e-10 before the multiple of the size (POV-Ray moves the
  // point on by the mortar and 1e-10): a box face at x = 7.5 in a joint's edge is mortar
  // however the hit point rounds.
  EXPECT_EQ(at(brick, {7.5 - 1e-13, 1, 1}), 0u);
  EXPECT_EQ(at(brick, {8 - 2e-10, 1, 1}), 0u);
  EXPECT_EQ(at(brick, {8 - 1e-11, 1, 1}), 1u);
  // POV-Ray's default colours: grey mortar, red brick.
  const Pigment plain = pattern_of("brick");
  ASSERT_EQ(plain.checker.size(), 2u);
  EXPECT_EQ(plain.checker[1].rgb.r, 0.6);

  // hexagon: unit sides in x-z, one centred at the origin; the cell centred at
  // (1.5 i, sqrt(3) (j + i / 2)) shows entry (j + 2 i) mod 3, whatever y is.
  const Pigment hex = pattern_of("hexagon rgb 0, rgb 0.5, rgb 1");
  const double s3 = std::sqrt(3.0);
  for (int i = -2; i <= 3; ++i)
    for (int j = -2; j <= 2; ++j) {
      const Vec3 c(1.5 * i, 7.3, s3 * (j + i / 2.0));
      const std::size_t want = static_cast<std::size_t>(((j + 2 * i) % 3 + 3) % 3);
      EXPECT_EQ(at(hex, c + Vec3(0.4, 0, 0.3)), want) << i << " " << j;
    }
  EXPECT_EQ(at(hex, {0.95, 0, 0}), 0u);  // inside the origin's cell (its corner is at x = 1)
  EXPECT_EQ(at(hex, {1.05, 0, 0.2}), 2u);

  // quilted: the offset v from the unit cube's centre, t = |v|, the cubic through control0
  // and control1, and the mean of |v| times it, by 2 / sqrt(3).
  const Pigment q = pattern_of("quilted control0 0.3 control1 0.7");
  EXPECT_EQ(q.control0, 0.3);
  const Vec3 p(0.1, 1.8, -0.35);
  const Vec3 v(0.1 - 0.5, 0.8 - 0.5, 0.65 - 0.5);
  const double t = length(v);
  const double f = t * t * t + 3 * t * (1 - t) * (1 - t) * 0.3 + 3 * t * t * (1 - t) * 0.7;
  EXPECT_NEAR(pattern_value(q, p),
              (std::abs(v.x) + std::abs(v.y) + std::abs(v.z)) * f * 2 / (3 * s3), 1e-12);
  // POV-Ray's defaults are control0 = control1 = 1, and its value is not wrapped (frequency 0)
  // unless a frequency is given.
  const Pigment dq = pattern_of("quilted");
  EXPECT_EQ(dq.control0, 1);
  EXPECT_EQ(dq.control1, 1);
  EXPECT_EQ(dq.frequency, 0);
  const Pigment big = pattern_of("quilted control0 3 control1 3");
  const Vec3 corner(0.95, 0.95, 0.95), w(0.45, 0.45, 0.45);
  const double tc = length(w);
  const double fc = tc * tc * tc + 9 * tc * (1 - tc) * (1 - tc) + 9 * tc * tc * (1 - tc);
  EXPECT_GT(pattern_value(big, corner), 1);
  EXPECT_NEAR(pattern_value(big, corner), 1.35 / 3 * fc * 2 / s3, 1e-12);

  // mandel: z <- z^2 + c from z = c = (x, y); the iteration (from 0) after which |z| > 2,
  // over the most; 1 inside the set.
  const Pigment m = pattern_of("mandel 20 color_map { [0 rgb 0] [1 rgb 1] }");
  EXPECT_EQ(m.max_iterations, 20);
  EXPECT_EQ(pattern_value(m, {0, 0, 0}), 1);
  EXPECT_EQ(pattern_value(m, {1, 1, 0}), 0);  // z1 = 1 + 3i escapes at once
  // c = 0.5: z1 = 0.75, z2 = 1.0625, z3 = 1.6289, z4 = 3.1533 > 2: iteration 3.
  EXPECT_DOUBLE_EQ(pattern_value(m, {0.5, 0, 0}), 3.0 / 20);
  const Pigment j = pattern_of("julia <0.5, 0>, 20 exponent 3 color_map { [0 rgb 0] [1 rgb 1] }");
  EXPECT_EQ(j.fractal_exponent, 3);
  // z0 = 1: z1 = 1.5, z2 = 3.875: iteration 1.
  EXPECT_DOUBLE_EQ(pattern_value(j, {1, 0, 5}), 1.0 / 20);
  // A color_map's last entries at the same value: the last shows (the fractals' interiors).
  const Pigment inside = pattern_of("mandel 20 color_map { [0 rgb 0] [1 rgb 0.5] [1 rgb 1] }");
  const ColorSpace space;
  EXPECT_EQ(evaluate_pigment(inside, {0, 0, 0}, space).rgb.r, 1);
  // radial without a map: POV-Ray's own, magenta two thirds of the way round (at +z's side).
  const RGBFT magenta = evaluate_pigment(pattern_of("radial"), {-0.5, 0, std::sqrt(0.75)}, space);
  EXPECT_NEAR(magenta.rgb.r, 1, 1e-9);
  EXPECT_NEAR(magenta.rgb.g, 0, 1e-9);
  EXPECT_NEAR(magenta.rgb.b, 1, 1e-9);
}

TEST(BuiltinPatterns, AveragePigmentWeighsItsEntries) {
  const Pigment a = pattern_of("average pigment_map { [1 rgb 1] [3 rgb <0, 1, 0>] [rgb 0] }");
  ASSERT_EQ(a.pigment_map.size(), 3u);
  EXPECT_EQ(a.pigment_map[2].value, 1);  // a weight left out is 1
  const RGBFT c = evaluate_pigment(a, {0.3, 0.2, 0.1}, ColorSpace{});
  EXPECT_DOUBLE_EQ(c.rgb.r, 1.0 / 5);
  EXPECT_DOUBLE_EQ(c.rgb.g, 4.0 / 5);
}

TEST(BuiltinPatterns, TexturePatternsHoldTheirEntries) {
  Parser p;
  const Scene s = p.parse_string(
      "#declare A = texture { pigment { rgb 1 } finish { phong 1 } }\n"
      "sphere { 0, 1 texture { checker texture { A } texture { pigment { rgb 0 } } scale 2 } }\n"
      "sphere { 0, 1 texture { gradient x texture_map { [0.2 A] [0.8 pigment { rgb 0.5 } "
      "finish { ambient 0.3 }] } } }\n"
      "sphere { 0, 1 texture { average texture_map { [A] [3 pigment { rgb 0 }] } } }\n"
      "sphere { 0, 1 texture { brick texture { A }, texture { A } mortar 0.2 } }\n",
      "scene.pov");
  ASSERT_EQ(s.objects.size(), 4u);
  const Texture& c = *s.objects[0].texture;
  ASSERT_TRUE(c.patterned());
  EXPECT_EQ(c.pigment.pattern, Pigment::Pattern::Checker);
  ASSERT_EQ(c.map.size(), 2u);
  EXPECT_EQ(c.map[0].texture.finish.phong, 1);
  // The texture's scale moves the pattern and its entries.
  EXPECT_EQ(c.pigment.transform.fwd.point(Vec3(1, 0, 0)).x, 2);
  const Texture& g = *s.objects[1].texture;
  EXPECT_EQ(g.pigment.pattern, Pigment::Pattern::Gradient);
  ASSERT_EQ(g.map.size(), 2u);
  EXPECT_EQ(g.map[1].value, 0.8);
  EXPECT_EQ(g.map[1].texture.finish.ambient.r, 0.3);
  const Texture& a = *s.objects[2].texture;
  EXPECT_EQ(a.pigment.pattern, Pigment::Pattern::Average);
  EXPECT_EQ(a.map[0].value, 1);
  EXPECT_EQ(a.map[1].value, 3);
  EXPECT_EQ(s.objects[3].texture->pigment.mortar, 0.2);
  EXPECT_EQ(parse_error("sphere { 0, 1 texture { gradient x } }"),
            "scene.pov:1:25: a texture pattern ('texture { gradient ... }') needs a texture_map");
  EXPECT_EQ(parse_error("sphere { 0, 1 texture { checker texture { } texture { } pigment { } } }"),
            "scene.pov:1:57: 'pigment' cannot appear in a patterned texture (give it to its "
            "entries)");
  EXPECT_EQ(parse_error("sphere { 0, 1 texture { checker texture { } texture { } } "
                        "texture { pigment { rgbt 1 } } }"),
            "scene.pov:1:59: a layered texture with a patterned layer is outside the built-in "
            "engine's subset (try --engine povray)");
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { mandel 20 } }"),
            "scene.pov:1:15: a fractal pigment without a color_map (POV-Ray's own default "
            "colours) is outside the built-in engine's subset (try --engine povray)");
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { mandel 20 interior 1, 1 } }"),
            "scene.pov:1:35: a fractal pattern's 'interior' type is outside the built-in "
            "engine's subset (try --engine povray)");
}

// normal_map: the two entries around the value tilt the normal on their own, and the normals
// are blended by the weights; slope_map: the value read as a height through the Hermite cubic,
// its slopes per unit of the weight between two entries, not of the value (POV-Ray's: the
// same entries half as far apart make a ramp twice as steep). Quilted leans by its own
// formula, not its value's slope: the offset v from the cube's centre times the cubic at |v|
// (by 2 / sqrt(3)) times the bump size, added to the unit normal.
TEST(BuiltinPatterns, NormalMapsBlendNormalsAndSlopeMapsShapeTheBumps) {
  Parser p;
  const Scene s = p.parse_string(
      "plane { y, 0 normal { gradient z normal_map { [0 gradient x 1] [1 gradient x, -1] } } }\n"
      "plane { y, 0 normal { gradient x 1 slope_map { [0 <0, 0>] [1 <1, 0>] } } }\n"
      "plane { y, 0 normal { gradient x 1 slope_map { [0 <0, 1>] [0.5 <0.5, 1>] } } }\n"
      "plane { y, 0 normal { quilted 0.8 control0 0.2 control1 0.6 } }\n",
      "scene.pov");
  ASSERT_EQ(s.objects.size(), 4u);
  const Normal& n = *s.objects[0].texture->normal;
  ASSERT_EQ(n.normal_map.size(), 2u);
  EXPECT_EQ(n.normal_map[1].normal.amount, -1);
  const Vec3 up(0, 1, 0);
  // At z = 0.25 the first entry weighs 0.75: the x tilts are 0.75 (-2/15) + 0.25 (2/15).
  const Vec3 a = perturbed_normal(n.normal_map[0].normal, n.pattern.transform, {0.3, 0, 0.25}, up);
  const Vec3 b = perturbed_normal(n.normal_map[1].normal, n.pattern.transform, {0.3, 0, 0.25}, up);
  const Vec3 mixed = normalize(a * 0.75 + b * 0.25);
  const Vec3 got = perturbed_normal(n, n.pattern.transform, {0.3, 0, 0.25}, up);
  EXPECT_NEAR(got.x, mixed.x, 1e-9);
  EXPECT_NEAR(got.y, mixed.y, 1e-9);
  EXPECT_LT(got.x, 0);
  const Normal& sl = *s.objects[1].texture->normal;
  ASSERT_EQ(sl.slope_map.size(), 2u);
  // Heights 0 and 1 with flat ends: the cubic 3v^2 - 2v^3, steepest (1.5) at v = 0.5 and flat
  // at the ends, where the plain gradient would have slope 1.
  const Vec3 mid = perturbed_normal(sl, sl.pattern.transform, {0.5, 0, 0}, up);
  const Vec3 end = perturbed_normal(sl, sl.pattern.transform, {0.05, 0, 0}, up);
  EXPECT_NEAR(mid.x / mid.y, -1.5 * 2 / 15, 1e-3);
  EXPECT_GT(end.x / end.y, -0.5 * 2 / 15);
  // Heights 0 to 0.5 over values 0 to 0.5 (the weight w = 2v), both slopes 1 per unit of w.
  const Normal& half = *s.objects[2].texture->normal;
  // h(w) = w^3 (1 + 1 - 1) - w^2 (2 + 1 - 1.5) + w = w^3 - 1.5 w^2 + w; dh/dv = 2 h'(w), 0.5
  // at w = 0.5 (where h'' = 0, so the tetrahedron leaves only a third-order error); with
  // the slopes per unit of the value it would be the straight ramp's 1.
  const Vec3 ramp = perturbed_normal(half, half.pattern.transform, {0.25, 0, 0}, up);
  EXPECT_NEAR(ramp.x / ramp.y, -0.5 * 2 / 15, 1e-3);
  const Normal& qn = *s.objects[3].texture->normal;
  const Vec3 at(0.7, 0.1, 0.35), v(0.2, 0.1 - 0.5, 0.35 - 0.5);
  const double t = length(v);
  const double f = (t * t * t + 3 * t * (1 - t) * (1 - t) * 0.2 + 3 * t * t * (1 - t) * 0.6) * 2 /
                   std::sqrt(3.0);
  const Vec3 want = normalize(up + v * (f * 0.8));
  const Vec3 quilt = perturbed_normal(qn, qn.pattern.transform, at, up);
  EXPECT_NEAR(quilt.x, want.x, 1e-12);
  EXPECT_NEAR(quilt.y, want.y, 1e-12);
  EXPECT_NEAR(quilt.z, want.z, 1e-12);
}

TEST(BuiltinPatterns, WhatStaysOutsideIsRefusedWithItsPlace) {
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { bozo warp { repeat x } } }"),
            "scene.pov:1:37: 'warp { repeat }' is outside the built-in engine's subset (try "
            "--engine povray) (the subset has the turbulence warp)");
  EXPECT_EQ(
      parse_error("sphere { 0, 1 pigment { facets } }"),
      "scene.pov:1:25: 'facets' is outside the built-in engine's subset (try --engine povray)");
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { rgb 1 color_map { [0 rgb 0] } } }"),
            "scene.pov:1:31: 'color_map' needs a pattern before it (gradient, bozo, marble, ...)");
  EXPECT_EQ(parse_error("sphere { 0, 1 normal { bumps image_map { png \"a.png\" } } }"),
            "scene.pov:1:30: 'normal { image_map }' is outside the built-in engine's subset (try "
            "--engine povray)");
  EXPECT_EQ(
      parse_error("sphere { 0, 1 pigment { slope y } }"),
      "scene.pov:1:25: 'slope' is outside the built-in engine's subset (try --engine povray)");
}

}  // namespace
}  // namespace dispatcher::builtin
