// The GGX (Trowbridge-Reitz) microfacet lobes of the path model's rough surfaces: a rough
// reflection with Schlick's Fresnel (a conductor, or the coat over a diffuse base) and a rough
// dielectric (reflection and refraction with the exact Fresnel of each microfacet). The BSDFs
// are Walter et al. 2007 ("Microfacet Models for Refraction through Rough Surfaces") with
// the height-correlated Smith masking-shadowing; directions are drawn from the distribution
// of visible normals (Heitz 2018, "Sampling the GGX Distribution of Visible Normals"), as
// pbrt-v4 documents for its conductor and dielectric BxDFs.
//
// Every direction is in the local frame of the shading normal (z along it) on the side the
// path came from: wo points back along the path (wo.z > 0), wi is where light arrives from.
#pragma once

#include "adapters/builtin/geometry/vecmath.h"

namespace dispatcher::builtin {

// Below this alpha a lobe is smooth: the perfect mirror and smooth dielectric take over.
constexpr double kMinAlpha = 1e-4;

struct Ggx {
  double alpha;

  // The density of microfacet normals, per unit projected area (h.z > 0).
  double d(Vec3 h) const;
  // Smith's auxiliary function: masking G1(w) = 1 / (1 + lambda(w)).
  double lambda(Vec3 w) const;
  double g1(Vec3 w) const { return 1 / (1 + lambda(w)); }
  // Height-correlated masking and shadowing of the pair.
  double g(Vec3 wo, Vec3 wi) const { return 1 / (1 + lambda(wo) + lambda(wi)); }
  // The density of the normals seen from wo: G1(wo) max(0, wo.h) D(h) / wo.z.
  double visible_d(Vec3 wo, Vec3 h) const;
  // A normal drawn from visible_d(wo, .) with two uniform numbers.
  Vec3 sample_visible(Vec3 wo, double u1, double u2) const;
};

// Schlick's approximation of the Fresnel reflectance from its value at normal incidence.
inline Color schlick(Color f0, double cos_theta) {
  const double c = std::clamp(1 - cos_theta, 0.0, 1.0);
  const double c5 = (c * c) * (c * c) * c;
  return f0 + (Color(1) - f0) * c5;
}

// The reflectance at normal incidence of a dielectric interface of relative index ior.
inline double dielectric_f0(double ior) {
  const double r = (ior - 1) / (ior + 1);
  return r * r;
}

// A lobe's value for a pair of directions: the BSDF f (without the cosine) and the density
// (solid angle) of sampling wi from wo.
struct LobeValue {
  Color f;
  double pdf = 0;
};

// A sampled direction and its weight f * |cos(wi)| / pdf.
struct LobeSample {
  Vec3 wi;
  Color weight;
  double pdf = 0;
};

// Rough reflection whose Fresnel term is Schlick's from f0.
LobeValue rough_reflection(const Ggx& ggx, Color f0, Vec3 wo, Vec3 wi);
// false when the drawn direction leaves below the surface (the path ends).
bool sample_rough_reflection(const Ggx& ggx, Color f0, Vec3 wo, double u1, double u2,
                             LobeSample& s);

// Rough dielectric interface; eta = n on the far side / n on wo's side (pbrt's eta'). The
// transmitted radiance is not scaled by 1 / eta^2, as the smooth dielectric's is not: a path
// that enters a closed object leaves it again.
LobeValue rough_dielectric(const Ggx& ggx, double eta, Vec3 wo, Vec3 wi);
// u3 picks reflection (with the microfacet's Fresnel reflectance) or refraction.
bool sample_rough_dielectric(const Ggx& ggx, double eta, Vec3 wo, double u1, double u2, double u3,
                             LobeSample& s);

}  // namespace dispatcher::builtin
