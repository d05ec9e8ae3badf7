// The GGX lobes of the path model's rough surfaces (microfacet.h): densities that integrate to
// what sampling draws and agree with it sample by sample, a reciprocal BRDF, a white furnace
// that never gains energy, and the mirror as roughness goes to 0.
#include "adapters/builtin/render/microfacet.h"
#include "adapters/builtin/render/world.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>

namespace dispatcher::builtin {
namespace {

constexpr double kPi = std::numbers::pi;

Vec3 direction(double theta, double phi) {
  return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

// The integral of g over the sphere by the midpoint rule in (theta, phi).
double over_sphere(const std::function<double(Vec3)>& g, int n = 1200) {
  double sum = 0;
  const double dt = kPi / n, dp = 2 * kPi / n;
  for (int i = 0; i < n; ++i) {
    const double theta = (i + 0.5) * dt;
    for (int j = 0; j < n; ++j) sum += g(direction(theta, (j + 0.5) * dp)) * std::sin(theta);
  }
  return sum * dt * dp;
}

// A stratified grid of uniform pairs.
template <class F>
void for_grid(int n, F&& f) {
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) f((i + 0.5) / n, (j + 0.5) / n);
}

const Color kGold{1.0, 0.77, 0.34};

TEST(Microfacet, ReflectionDensityIntegratesToWhatSamplingDrawsAndMatchesEval) {
  for (double alpha : {0.15, 0.4, 0.8}) {
    for (double theta_o : {0.0, 0.7, 1.3}) {
      const Ggx ggx{alpha};
      const Vec3 wo = direction(theta_o, 0.3);
      const double integral =
          over_sphere([&](Vec3 wi) { return rough_reflection(ggx, kGold, wo, wi).pdf; });
      // Directions drawn below the surface end the path: the density covers the others only.
      int kept = 0, n = 300;
      double albedo = 0;
      for_grid(n, [&](double u1, double u2) {
        LobeSample s;
        if (!sample_rough_reflection(ggx, kGold, wo, u1, u2, s)) return;
        ++kept;
        const LobeValue e = rough_reflection(ggx, kGold, wo, s.wi);
        EXPECT_NEAR(e.pdf, s.pdf, 1e-9 * s.pdf);
        EXPECT_NEAR((e.f * (s.wi.z / e.pdf)).g, s.weight.g, 1e-9);
        albedo += s.weight.g;
      });
      const double fraction = static_cast<double>(kept) / (n * n);
      EXPECT_NEAR(integral, fraction, 0.01) << "alpha " << alpha << " theta " << theta_o;
      // Head on, the reflection leaves above the surface for normals within 45 degrees:
      // P(tan^2 < 1) = 1 / (1 + alpha^2) of the GGX normals; the rest of the sphere's 1.
      if (theta_o == 0) {
        EXPECT_NEAR(integral, 1 / (1 + alpha * alpha), 0.002);
      }
      // The BRDF's albedo by sampling and by the integral agree (sampling follows the density).
      const double by_grid = over_sphere(
          [&](Vec3 wi) { return rough_reflection(ggx, kGold, wo, wi).f.g * std::max(0.0, wi.z); });
      EXPECT_NEAR(albedo / (n * n), by_grid, 0.01) << "alpha " << alpha << " theta " << theta_o;
    }
  }
}

TEST(Microfacet, DielectricDensityCoversTheSphereAndMatchesEval) {
  for (double eta : {1.5, 1 / 1.5}) {
    for (double alpha : {0.2, 0.5}) {
      for (double theta_o : {0.2, 1.1}) {
        const Ggx ggx{alpha};
        const Vec3 wo = direction(theta_o, 1.0);
        const double integral =
            over_sphere([&](Vec3 wi) { return rough_dielectric(ggx, eta, wo, wi).pdf; }, 1600);
        int kept = 0, n = 200;
        double through = 0;
        for_grid(n, [&](double u1, double u2) {
          for (double u3 : {0.1, 0.35, 0.6, 0.85}) {
            LobeSample s;
            if (!sample_rough_dielectric(ggx, eta, wo, u1, u2, u3, s)) continue;
            ++kept;
            const LobeValue e = rough_dielectric(ggx, eta, wo, s.wi);
            EXPECT_NEAR(e.pdf, s.pdf, 1e-7 * s.pdf);
            EXPECT_NEAR(e.f.r * std::abs(s.wi.z) / e.pdf, s.weight.r, 1e-7);
            through += s.weight.r;
          }
        });
        const double draws = 4.0 * n * n;
        EXPECT_NEAR(integral, kept / draws, 0.015)
            << "eta " << eta << " alpha " << alpha << " theta " << theta_o;
        const double by_grid = over_sphere(
            [&](Vec3 wi) { return rough_dielectric(ggx, eta, wo, wi).f.r * std::abs(wi.z); }, 1600);
        EXPECT_NEAR(through / draws, by_grid, 0.015)
            << "eta " << eta << " alpha " << alpha << " theta " << theta_o;
        EXPECT_LE(by_grid, 1.0 + 1e-3);
      }
    }
  }
}

TEST(Microfacet, TheBrdfIsReciprocal) {
  const Ggx ggx{0.3};
  for (double a : {0.1, 0.6, 1.2}) {
    for (double b : {0.3, 0.9, 1.45}) {
      const Vec3 wo = direction(a, 0.2), wi = direction(b, 2.5);
      const Color f = rough_reflection(ggx, kGold, wo, wi).f;
      const Color back = rough_reflection(ggx, kGold, wi, wo).f;
      EXPECT_NEAR(f.r, back.r, 1e-12 * f.r);
      EXPECT_NEAR(f.b, back.b, 1e-12 * f.b);
      const double d = rough_dielectric(ggx, 1.5, wo, wi).f.r;
      EXPECT_NEAR(d, rough_dielectric(ggx, 1.5, wi, wo).f.r, 1e-12 * d);
    }
  }
}

TEST(Microfacet, WhiteFurnaceNeverGainsEnergy) {
  // A conductor with f0 = 1 reflects everything it does not mask: close to 1 when smooth,
  // less when rough (single scattering), never more than 1.
  for (double alpha : {0.05, 0.2, 0.5, 1.0}) {
    for (double theta_o : {0.0, 0.5, 1.0, 1.4}) {
      const Ggx ggx{alpha};
      const Vec3 wo = direction(theta_o, 0);
      double albedo = 0, most = 0;
      const int n = 200;
      for_grid(n, [&](double u1, double u2) {
        LobeSample s;
        if (!sample_rough_reflection(ggx, Color(1), wo, u1, u2, s)) return;
        albedo += s.weight.r;
        most = std::max(most, s.weight.r);
      });
      albedo /= n * n;
      std::printf("white furnace: alpha %.2f, theta %.1f: albedo %.4f\n", alpha, theta_o, albedo);
      EXPECT_LE(most, 1.0);
      EXPECT_LE(albedo, 1.0);
      if (alpha <= 0.05 && theta_o <= 1.0) {
        EXPECT_GT(albedo, 0.99) << "alpha " << alpha << " theta " << theta_o;
      }
    }
  }
}

TEST(Microfacet, RoughnessToZeroIsTheMirror) {
  const Vec3 wo = direction(0.8, 0.4);
  const Vec3 mirrored{-wo.x, -wo.y, wo.z};
  for (double alpha : {1e-2, 1e-3}) {
    const Ggx ggx{alpha};
    for_grid(8, [&](double u1, double u2) {
      LobeSample s;
      ASSERT_TRUE(sample_rough_reflection(ggx, kGold, wo, u1, u2, s));
      EXPECT_LT(length(s.wi - mirrored), 10 * alpha);
      const Color f = schlick(kGold, wo.z);
      EXPECT_NEAR(s.weight.b, f.b, 0.02);
    });
  }
  // Below the smallest alpha a finish is no rough surface: the perfect mirror renders it.
  Finish f;
  f.specular = 1;
  f.reflect_metallic = 1;
  f.roughness = 1e-9;
  EXPECT_EQ(microfacet_alpha(f), 0);
  f.roughness = 0.05;
  EXPECT_NEAR(microfacet_alpha(f), std::sqrt(0.1 / 1.1), 1e-12);
  f.specular = 0;
  EXPECT_EQ(microfacet_alpha(f), 0) << "a reflection without a highlight stays a mirror";
}

}  // namespace
}  // namespace dispatcher::builtin
