#include "adapters/builtin/render/microfacet.h"

#include "adapters/builtin/render/scattering.h"

#include <cmath>
#include <limits>
#include <numbers>

namespace dispatcher::builtin {

namespace {

constexpr double kPi = std::numbers::pi;

// The Fresnel reflectance of the microfacet h seen from wo (eta as in rough_dielectric).
double microfacet_fresnel(Vec3 wo, Vec3 h, double eta) {
  return refract_dielectric(-wo, h, 1 / eta).reflectance;
}

}  // namespace

double Ggx::d(Vec3 h) const {
  if (h.z <= 0) return 0;
  // 1 / (pi a^2 cos^4 (1 + tan^2 / a^2)^2), written with the sine so that it stays exact
  // near the normal at small alpha.
  const double e = (h.x * h.x + h.y * h.y) / (alpha * alpha) + h.z * h.z;
  return 1 / (kPi * alpha * alpha * e * e);
}

double Ggx::lambda(Vec3 w) const {
  if (w.z == 0) return std::numeric_limits<double>::infinity();
  const double tan2 = (w.x * w.x + w.y * w.y) / (w.z * w.z);
  return 0.5 * (std::sqrt(1 + alpha * alpha * tan2) - 1);
}

double Ggx::visible_d(Vec3 wo, Vec3 h) const {
  const double c = dot(wo, h);
  return c > 0 ? g1(wo) * c * d(h) / std::abs(wo.z) : 0;
}

Vec3 Ggx::sample_visible(Vec3 wo, double u1, double u2) const {
  // Stretch wo to the hemisphere configuration, draw a point on the projected half disc
  // that faces it, lift it onto the hemisphere and unstretch the normal.
  const Vec3 v = normalize(Vec3{alpha * wo.x, alpha * wo.y, wo.z});
  const double len2 = v.x * v.x + v.y * v.y;
  const Vec3 t1 = len2 > 0 ? Vec3{-v.y, v.x, 0} / std::sqrt(len2) : Vec3{1, 0, 0};
  const Vec3 t2 = cross(v, t1);
  const double r = std::sqrt(u1), phi = 2 * kPi * u2;
  const double p1 = r * std::cos(phi);
  const double s = 0.5 * (1 + v.z);
  const double p2 = (1 - s) * std::sqrt(std::max(0.0, 1 - p1 * p1)) + s * r * std::sin(phi);
  const Vec3 nh = t1 * p1 + t2 * p2 + v * std::sqrt(std::max(0.0, 1 - p1 * p1 - p2 * p2));
  return normalize(Vec3{alpha * nh.x, alpha * nh.y, std::max(1e-12, nh.z)});
}

LobeValue rough_reflection(const Ggx& ggx, Color f0, Vec3 wo, Vec3 wi) {
  if (wo.z <= 0 || wi.z <= 0) return {};
  const Vec3 h = normalize(wo + wi);
  const double c = dot(wo, h);
  return {schlick(f0, c) * (ggx.d(h) * ggx.g(wo, wi) / (4 * wo.z * wi.z)),
          ggx.visible_d(wo, h) / (4 * c)};
}

bool sample_rough_reflection(const Ggx& ggx, Color f0, Vec3 wo, double u1, double u2,
                             LobeSample& s) {
  const Vec3 h = ggx.sample_visible(wo, u1, u2);
  const double c = dot(wo, h);
  s.wi = h * (2 * c) - wo;
  if (s.wi.z <= 0 || c <= 0) return false;
  // f cos / pdf = F G / G1(wo): the density's D and cosines cancel.
  s.weight = schlick(f0, c) * (ggx.g(wo, s.wi) / ggx.g1(wo));
  s.pdf = ggx.visible_d(wo, h) / (4 * c);
  return s.pdf > 0;
}

LobeValue rough_dielectric(const Ggx& ggx, double eta, Vec3 wo, Vec3 wi) {
  if (wo.z <= 0 || wi.z == 0) return {};
  if (wi.z > 0) {
    const Vec3 h = normalize(wo + wi);
    const double c = dot(wo, h);
    const double f = microfacet_fresnel(wo, h, eta);
    return {Color(f * ggx.d(h) * ggx.g(wo, wi) / (4 * wo.z * wi.z)),
            f * ggx.visible_d(wo, h) / (4 * c)};
  }
  // The generalised half vector of a refraction, on wo's side.
  Vec3 h = wi * eta + wo;
  if (dot(h, h) == 0) return {};
  h = normalize(h);
  if (h.z < 0) h = -h;
  const double ci = dot(wi, h), co = dot(wo, h);
  if (ci >= 0 || co <= 0) return {};  // a microfacet seen from behind refracts nothing
  const double t = 1 - microfacet_fresnel(wo, h, eta);
  const double denom = (ci + co / eta) * (ci + co / eta);
  const double dwh_dwi = -ci / denom;
  return {Color(t * ggx.d(h) * ggx.g(wo, wi) * co * dwh_dwi / (wo.z * -wi.z)),
          t * ggx.visible_d(wo, h) * dwh_dwi};
}

bool sample_rough_dielectric(const Ggx& ggx, double eta, Vec3 wo, double u1, double u2, double u3,
                             LobeSample& s) {
  const Vec3 h = ggx.sample_visible(wo, u1, u2);
  const double co = dot(wo, h);
  if (co <= 0) return false;
  const Refraction r = refract_dielectric(-wo, h, 1 / eta);
  if (u3 < r.reflectance) {
    s.wi = h * (2 * co) - wo;
    if (s.wi.z <= 0) return false;
    s.pdf = r.reflectance * ggx.visible_d(wo, h) / (4 * co);
  } else {
    s.wi = r.refracted;
    if (s.wi.z >= 0) return false;
    const double ci = dot(s.wi, h);
    const double denom = (ci + co / eta) * (ci + co / eta);
    s.pdf = (1 - r.reflectance) * ggx.visible_d(wo, h) * -ci / denom;
  }
  // Either way f |cos| / pdf = G / G1(wo): the Fresnel choice cancels its own factor.
  s.weight = Color(ggx.g(wo, s.wi) / ggx.g1(wo));
  return s.pdf > 0;
}

}  // namespace dispatcher::builtin
