#include "adapters/builtin/integrator.h"

#include <cmath>

namespace dispatcher::builtin {

namespace {

// Unpolarised Fresnel reflectance of a smooth dielectric; eta = n_incident / n_transmitted.
double fresnel_dielectric(double cos_i, double cos_t, double eta) {
  const double rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  const double rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

enum class Lobe { Diffuse, Mirror, Transmission, None };

// Picks a lobe with the material's probabilities; rounding never selects an empty lobe.
Lobe choose_lobe(const Material& m, double u) {
  if (m.p_diffuse > 0 && (u < m.p_diffuse || (m.p_mirror == 0 && m.p_transmission == 0))) {
    return Lobe::Diffuse;
  }
  if (m.p_mirror > 0 && (u < m.p_diffuse + m.p_mirror || m.p_transmission == 0)) {
    return Lobe::Mirror;
  }
  if (m.p_transmission > 0) return Lobe::Transmission;
  return Lobe::None;
}

}  // namespace

Color path_radiance(const World& world, Ray ray, const PixelSampler& sampler, int max_depth) {
  Color radiance(0), throughput(1);
  for (int depth = 0; depth < max_depth; ++depth) {
    Hit hit;
    if (!world.intersect(ray, kInfinity, hit)) {
      radiance += throughput * world.background();
      break;
    }
    const Material& m = world.material(*hit.primitive);
    radiance += throughput * m.emission;

    // n: the normal on the side the ray came from (every surface is two-sided).
    const bool outside = dot(ray.d, hit.normal) < 0;
    const Vec3 n = outside ? hit.normal : -hit.normal;
    const double eps = ray_offset(hit.point);
    const Vec3 above = hit.point + n * eps, below = hit.point - n * eps;

    if (m.has_direct()) {
      // A point light of colour I gives irradiance pi * I * cos(theta), so with the Lambert
      // BRDF diffuse / pi the reflected radiance is diffuse * I * cos(theta): POV-Ray's
      // diffuse term. The phong highlight is POV-Ray's, I * phong * cos(alpha)^phong_size.
      const Vec3 mirrored = reflect(ray.d, n);
      for (const Light& light : world.lights()) {
        const Vec3 to = light.position - hit.point;
        const double dist = length(to);
        if (dist == 0) continue;
        const Vec3 l = to / dist;
        const double cos_theta = dot(n, l);
        if (cos_theta <= 0) continue;
        Color f = m.diffuse * cos_theta;
        if (!m.phong.is_black()) {
          const double c = dot(mirrored, l);
          if (c > 0) f += m.phong * std::pow(c, m.phong_size);
        }
        if (f.is_black()) continue;
        const Color seen = light.shadowless ? Color(1) : world.visibility(above, light.position);
        if (seen.is_black()) continue;
        radiance += throughput * f * light.color * seen * light.attenuation(dist);
      }
    }
    if (depth + 1 >= max_depth) break;

    const std::uint32_t dim = kFirstBounceDimension + kDimensionsPerBounce * depth;
    switch (choose_lobe(m, sampler.get(dim))) {
      case Lobe::Diffuse:
        // Cosine sampling: BRDF * cos / pdf = diffuse.
        throughput *= m.diffuse / m.p_diffuse;
        ray = {above, sample_cosine_hemisphere(n, sampler.get(dim + 1), sampler.get(dim + 2))};
        break;
      case Lobe::Mirror:
        throughput *= m.mirror / m.p_mirror;
        ray = {above, reflect(ray.d, n)};
        break;
      case Lobe::Transmission: {
        throughput *= m.transmission / m.p_transmission;
        if (m.ior == 1) {  // filter/transmit without refraction: the ray goes straight on
          ray.o = below;
          break;
        }
        const double eta = outside ? 1 / m.ior : m.ior;
        const double cos_i = -dot(ray.d, n);
        const double sin2_t = eta * eta * std::max(0.0, 1 - cos_i * cos_i);
        const double cos_t = sin2_t < 1 ? std::sqrt(1 - sin2_t) : 0;
        const double fresnel = sin2_t < 1 ? fresnel_dielectric(cos_i, cos_t, eta) : 1;
        if (sampler.get(dim + 3) < fresnel) {
          ray = {above, reflect(ray.d, n)};
        } else {
          ray = {below, normalize(ray.d * eta + n * (eta * cos_i - cos_t))};
        }
        break;
      }
      case Lobe::None:
        return radiance;  // the surface absorbs everything
    }

    // Russian roulette once the path has lost energy (pbrt-v4's rule).
    const double t = throughput.max();
    if (depth >= 2 && t < 1) {
      const double q = std::max(0.0, 1 - t);
      if (sampler.get(dim + 4) < q) break;
      throughput = throughput / (1 - q);
    }
  }
  return radiance;
}

Color render_sample(const World& world, int x, int y, int sample, std::uint64_t seed,
                    int max_depth) {
  const PixelSampler sampler(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y),
                             static_cast<std::uint32_t>(sample), seed);
  const double fx = x + sampler.get(0), fy = y + sampler.get(1);
  const Camera& camera = world.camera();
  const Ray ray = camera.has_lens() ? camera.generate(fx, fy, sampler.get(2), sampler.get(3))
                                    : camera.generate(fx, fy, 0, 0);
  return path_radiance(world, ray, sampler, max_depth);
}

}  // namespace dispatcher::builtin
