#include "adapters/builtin/render/integrator.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "adapters/builtin/render/scattering.h"

namespace dispatcher::builtin {

namespace {

constexpr double kPi = std::numbers::pi;

// Veach's power heuristic for one sample from each of two strategies.
double power_heuristic(double pdf, double other) {
  const double a = pdf * pdf, b = other * other;
  return a + b > 0 ? a / (a + b) : 0;
}

}  // namespace

PathIntegrator::PathIntegrator(const World& world, const TransportSettings& settings,
                               std::unique_ptr<PhotonMap> given)
    : world_(world), settings_(settings) {
  if constexpr (!kFullTransport) return;  // the stripped build: none of it
  features_.lens = world.camera().has_lens();
  for (const Light& l : world.lights()) {
    features_.area_lights |= l.area && (l.size1 > 1 || l.size2 > 1);
    features_.shadow_rays |= !l.shadowless;
  }
  for (const std::string& f : world.features()) {
    features_.transmission |= f == "refraction" || f == "transparency";
  }
  if (settings.emitters != EmitterStrategy::BsdfOnly) {
    emitters_ = EmitterSet(world);
    features_.emitter_sampling = !emitters_.empty();
  }
  if (settings.photons > 0 && scene_has_caustics(world)) {
    PhotonSettings ps;
    ps.count = settings.photons;
    ps.radius = settings.photon_radius;
    ps.max_depth = settings.max_depth;
    ps.seed = settings.seed;
    ps.threads = settings.threads;
    photon_map_ = given ? std::move(given) : std::make_unique<PhotonMap>(world, ps);
    features_.photon_map = true;
  }
  features_.clamp = settings.clamp > 0;
}

Color PathIntegrator::radiance(Ray ray, const PixelSampler& sampler) const {
  const TransportFeatures& on = features_;
  const int max_depth = settings_.max_depth;
  Color radiance(0), throughput(1);
  std::uint8_t skip = kNoImage;  // camera rays do not see no_image objects
  // The density (solid angle) of the diffuse bounce that sent `ray`; 0 after a camera ray or
  // a mirror or glass bounce, where no emitter was sampled.
  double bounce_pdf = 0;
  Vec3 bounce_from;
  bool caustics_pending = on.photon_map;
  for (int depth = 0; depth < max_depth; ++depth) {
    Hit hit;
    if (!world_.intersect(ray, 0, kInfinity, hit, skip)) {
      radiance += throughput * world_.escape_radiance(ray.d);
      break;
    }
    const Material m = world_.material_at(*hit.primitive, hit.point);
    const Finish& finish = world_.texture(*hit.primitive).finish;
    if (!m.emission.is_black()) {
      double weight = 1;
      if constexpr (kFullTransport) {
        if (on.emitter_sampling && bounce_pdf > 0) {
          const double pa = emitters_.pdf_area(hit.primitive);
          if (pa > 0) {
            const double pl = area_to_solid_angle(pa, bounce_from, hit.point, hit.normal);
            weight = settings_.emitters == EmitterStrategy::LightOnly ? 0
                                                                      : power_heuristic(bounce_pdf, pl);
          }
        }
      }
      radiance += throughput * m.emission * weight;
    }

    // n: the normal on the side the ray came from (every surface is two-sided).
    const bool outside = dot(ray.d, hit.normal) < 0;
    const Vec3 n = outside ? hit.normal : -hit.normal;
    const Vec3 above = spawn_origin(hit, n);
    // At the first diffuse vertex light through refracting surfaces arrives as caustics from
    // the photon map, so there shadow rays stop at them; deeper vertices keep POV-Ray's
    // tinted shadows, which are cheaper than a gather and not seen directly.
    const bool gather = kFullTransport && caustics_pending && !m.diffuse.is_black();
    const bool refractors_block = gather;
    if (gather) caustics_pending = false;

    if (m.has_direct()) {
      // A point light of colour I gives irradiance pi * I * cos(theta), so with the Lambert
      // BRDF diffuse / pi the reflected radiance is diffuse * I * cos(theta): POV-Ray's
      // diffuse term (with its brilliance exponent on the cosine). The highlights are
      // POV-Ray's: phong I * phong * cos(alpha)^phong_size, specular with the half vector.
      const Vec3 mirrored = reflect(ray.d, n);
      for (std::size_t li = 0; li < world_.lights().size(); ++li) {
        const Light& light = world_.lights()[li];
        Vec3 target = light.position;
        if constexpr (kFullTransport) {
          if (on.area_lights) {
            const auto dim = kAreaLightDimension + static_cast<std::uint32_t>(depth * 64 + li * 2);
            target = light.point(sampler.get(dim), sampler.get(dim + 1));
          }
        }
        const Vec3 to = target - hit.point;
        const double dist = length(to);
        if (dist == 0) continue;
        const Vec3 l = to / dist;
        const double cos_theta = dot(n, l);
        if (cos_theta <= 0) continue;
        // POV-Ray aims the light from its centre unless each point illuminates on its own.
        const double att = light.area_illumination
                               ? light.attenuation(l, dist)
                               : light.attenuation(normalize(light.position - hit.point), dist);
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
        const Color seen = light.shadowless ? Color(1) : world_.visibility(above, target, refractors_block);
        if (seen.is_black()) continue;
        radiance += throughput * f * light.color * seen * att;
      }
      if constexpr (kFullTransport) {
        if (on.emitter_sampling && !m.diffuse.is_black()) {
          // One point on one emitter, weighed against the diffuse bounce that could hit it.
          const std::uint32_t dim = kEmitterDimension + 3 * static_cast<std::uint32_t>(depth);
          const EmitterSample s = emitters_.sample(sampler.get(dim), sampler.get(dim + 1),
                                                   sampler.get(dim + 2));
          const Vec3 to = s.point - hit.point;
          const double dist = length(to);
          if (dist > 0 && s.pdf_area > 0 && !s.emission.is_black()) {
            const Vec3 l = to / dist;
            const double cos_theta = dot(n, l);
            const double pl = area_to_solid_angle(s.pdf_area, hit.point, s.point, s.normal);
            if (cos_theta > 0 && pl > 0) {
              const double pb = m.p_diffuse * cos_theta / kPi;
              const double weight =
                  settings_.emitters == EmitterStrategy::Mis ? power_heuristic(pl, pb) : 1;
              // Stop just short of the emitter, so that it does not shadow itself: by more
              // than the sampled point's rounding, and a hair of the distance (scale-free).
              const Vec3 end = s.point - l * (rounding_gamma(16) * max_abs(s.point) + 1e-9 * dist);
              const Color seen = world_.visibility(above, end, refractors_block);
              if (!seen.is_black()) {
                radiance += throughput * m.diffuse * s.emission * seen *
                            (cos_theta / kPi * weight / pl);
              }
            }
          }
        }
        if (gather) {
          radiance += throughput * m.diffuse * (photon_map_->irradiance(hit.point, n) / kPi);
        }
      }
    }
    if (depth + 1 >= max_depth) break;

    const std::uint32_t dim = kFirstBounceDimension + kDimensionsPerBounce * depth;
    bounce_pdf = 0;
    switch (choose_lobe(m, sampler.get(dim))) {
      case Lobe::Diffuse:
        // Cosine sampling: BRDF * cos / pdf = diffuse.
        throughput *= m.diffuse / m.p_diffuse;
        ray = {above, sample_cosine_hemisphere(n, sampler.get(dim + 1), sampler.get(dim + 2))};
        bounce_pdf = m.p_diffuse * std::max(0.0, dot(n, ray.d)) / kPi;
        bounce_from = hit.point;
        skip = 0;
        break;
      case Lobe::Mirror:
        throughput *= m.mirror / m.p_mirror;
        ray = {above, reflect(ray.d, n)};
        skip = kNoReflection;
        break;
      case Lobe::Transmission: {
        if constexpr (!kFullTransport) return radiance;  // the stripped build: no transparency
        throughput *= m.transmission / m.p_transmission;
        if (m.ior == 1) {  // filter/transmit without refraction: the ray goes straight on
          ray.o = spawn_origin(hit, -n);
          break;
        }
        skip = 0;
        const Refraction r = refract_dielectric(ray.d, n, outside ? 1 / m.ior : m.ior);
        if (sampler.get(dim + 3) < r.reflectance) {
          ray = {above, reflect(ray.d, n)};
        } else {
          ray = {spawn_origin(hit, -n), r.refracted};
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

Color PathIntegrator::sample(int x, int y, int sample) const {
  const PixelSampler sampler(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y),
                             static_cast<std::uint32_t>(sample), settings_.seed);
  const double fx = x + sampler.get(0), fy = y + sampler.get(1);
  const Camera& camera = world_.camera();
  double lens_u = 0.5, lens_v = 0.5;  // the lens centre, if there is a lens
  if constexpr (kFullTransport) {
    if (features_.lens) {
      lens_u = sampler.get(2);
      lens_v = sampler.get(3);
    }
  }
  Color c = radiance(camera.generate(fx, fy, lens_u, lens_v), sampler);
  if constexpr (kFullTransport) {
    if (features_.clamp) {
      const double peak = c.max();
      if (peak > settings_.clamp) c *= settings_.clamp / peak;
    }
  }
  return c;
}

}  // namespace dispatcher::builtin
