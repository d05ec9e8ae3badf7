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


// A point on an area light for one shadow ray of the path model (uniform over the
// rectangle, or the disc of a circular light); the centre for point lights.
Vec3 light_point(const Light& light, const PixelSampler& sampler, std::uint32_t dim) {
  if (!light.area || (light.size1 <= 1 && light.size2 <= 1)) return light.position;
  double u = sampler.get(dim) - 0.5, v = sampler.get(dim + 1) - 0.5;
  if (light.circular) {
    double dx, dy;
    sample_disk(u + 0.5, v + 0.5, dx, dy);
    u = dx * 0.5;
    v = dy * 0.5;
  }
  return light.position + light.axis1 * (light.size1 > 1 ? u : 0) +
         light.axis2 * (light.size2 > 1 ? v : 0);
}

}  // namespace

Color path_radiance(const World& world, Ray ray, const PixelSampler& sampler, int max_depth) {
  Color radiance(0), throughput(1);
  std::uint8_t skip = kNoImage;  // camera rays do not see no_image objects
  for (int depth = 0; depth < max_depth; ++depth) {
    Hit hit;
    if (!world.intersect(ray, 0, kInfinity, hit, skip)) {
      radiance += throughput * world.escape_radiance(ray.d);
      break;
    }
    const Material m = world.material_at(*hit.primitive, hit.point);
    const Finish& finish = world.texture(*hit.primitive).finish;
    radiance += throughput * m.emission;

    // n: the normal on the side the ray came from (every surface is two-sided).
    const bool outside = dot(ray.d, hit.normal) < 0;
    const Vec3 n = outside ? hit.normal : -hit.normal;
    const Vec3 above = spawn_origin(hit, n), below = spawn_origin(hit, -n);

    if (m.has_direct()) {
      // A point light of colour I gives irradiance pi * I * cos(theta), so with the Lambert
      // BRDF diffuse / pi the reflected radiance is diffuse * I * cos(theta): POV-Ray's
      // diffuse term (with its brilliance exponent on the cosine). The highlights are
      // POV-Ray's: phong I * phong * cos(alpha)^phong_size, specular with the half vector.
      const Vec3 mirrored = reflect(ray.d, n);
      for (std::size_t li = 0; li < world.lights().size(); ++li) {
        const Light& light = world.lights()[li];
        const Vec3 target = light_point(light, sampler, kAreaLightDimension +
                                                            static_cast<std::uint32_t>(depth * 64 + li * 2));
        const Vec3 to = target - hit.point;
        const double dist = length(to);
        if (dist == 0) continue;
        const Vec3 l = to / dist;
        const double cos_theta = dot(n, l);
        if (cos_theta <= 0) continue;
        const double att = light.attenuation(normalize(light.position - hit.point), dist);
        if (att <= 0) continue;
        const double shade = finish.brilliance == 1 ? cos_theta : std::pow(cos_theta, finish.brilliance);
        Color f = m.diffuse * shade;
        if (!light.shadowless) {
          if (!m.phong.is_black()) {
            const double c = dot(mirrored, l);
            if (c > 0) f += m.phong * std::pow(c, m.phong_size);
          }
          if (!m.specular.is_black()) {
            const Vec3 half = normalize(l - ray.d);
            const double c = dot(half, n);
            if (c > 0) f += m.specular * std::pow(c, m.specular_exponent);
          }
        }
        if (f.is_black()) continue;
        const Color seen = light.shadowless ? Color(1) : world.visibility(above, target);
        if (seen.is_black()) continue;
        radiance += throughput * f * light.color * seen * att;
      }
    }
    if (depth + 1 >= max_depth) break;

    const std::uint32_t dim = kFirstBounceDimension + kDimensionsPerBounce * depth;
    switch (choose_lobe(m, sampler.get(dim))) {
      case Lobe::Diffuse:
        // Cosine sampling: BRDF * cos / pdf = diffuse.
        throughput *= m.diffuse / m.p_diffuse;
        ray = {above, sample_cosine_hemisphere(n, sampler.get(dim + 1), sampler.get(dim + 2))};
        skip = 0;
        break;
      case Lobe::Mirror:
        throughput *= m.mirror / m.p_mirror;
        ray = {above, reflect(ray.d, n)};
        skip = kNoReflection;
        break;
      case Lobe::Transmission: {
        throughput *= m.transmission / m.p_transmission;
        if (m.ior == 1) {  // filter/transmit without refraction: the ray goes straight on
          ray.o = below;
          break;
        }
        skip = 0;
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
