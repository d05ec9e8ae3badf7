// How the path model's materials scatter: the choice of lobe and the smooth dielectric,
// shared by camera paths (integrator.cpp) and photons (photon_map.cpp), so both see the
// same surfaces.
#pragma once

#include "adapters/builtin/render/world.h"

#include <algorithm>
#include <cmath>

namespace dispatcher::builtin {

// Unpolarised Fresnel reflectance of a smooth dielectric; eta = n_incident / n_transmitted.
inline double fresnel_dielectric(double cos_i, double cos_t, double eta) {
  const double rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  const double rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

enum class Lobe { Diffuse, Mirror, Transmission, None };

// Whether choose_lobe's answer needs u at all: not for a material of one lobe (or none).
inline bool one_lobe(const Material& m) {
  return (m.p_diffuse > 0) + (m.p_mirror > 0) + (m.p_transmission > 0) <= 1;
}

// Picks a lobe with the material's probabilities; rounding never selects an empty lobe.
inline Lobe choose_lobe(const Material& m, double u) {
  if (m.p_diffuse > 0 && (u < m.p_diffuse || (m.p_mirror == 0 && m.p_transmission == 0))) {
    return Lobe::Diffuse;
  }
  if (m.p_mirror > 0 && (u < m.p_diffuse + m.p_mirror || m.p_transmission == 0)) {
    return Lobe::Mirror;
  }
  if (m.p_transmission > 0) return Lobe::Transmission;
  return Lobe::None;
}

// A ray of direction d meeting a dielectric of relative index eta (n_incident / n_other)
// where n faces the ray: the Fresnel reflectance and the refracted direction (total internal
// reflection: reflectance 1).
struct Refraction {
  double reflectance = 1;
  Vec3 refracted;
};

inline Refraction refract_dielectric(Vec3 d, Vec3 n, double eta) {
  Refraction r;
  const double cos_i = -dot(d, n);
  const double sin2_t = eta * eta * std::max(0.0, 1 - cos_i * cos_i);
  if (sin2_t >= 1) return r;
  const double cos_t = std::sqrt(1 - sin2_t);
  r.reflectance = fresnel_dielectric(cos_i, cos_t, eta);
  r.refracted = normalize(d * eta + n * (eta * cos_i - cos_t));
  return r;
}

}  // namespace dispatcher::builtin
