#include "adapters/builtin/render/integrator.h"

#include "adapters/builtin/render/scattering.h"

#include <algorithm>
#include <cmath>
#include <numbers>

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
  filter_ = PixelFilter(settings.pixel_filter);
  features_.pixel_filter = !filter_.is_box();
}

// What a camera path carries from one vertex to the next.
struct PathIntegrator::Path {
  Ray ray;
  Color throughput{1};
  std::uint8_t skip = kNoImage;  // camera rays do not see no_image objects
  // After a diffuse bounce: no_radiosity objects are passed over from then on.
  std::uint8_t scattered = 0;
  // The density (solid angle) of the diffuse bounce that sent `ray`; 0 after a camera ray or
  // a mirror or glass bounce, where no emitter was sampled.
  double bounce_pdf = 0;
  Vec3 bounce_from{};
};

// A surface point of the path as light arrives at it.
struct PathIntegrator::Vertex {
  const Hit& hit;
  const Material& m;
  const Finish& finish;
  Vec3 wi;       // the direction the path arrived in
  Vec3 n;        // the normal on the side the path came from (every surface is two-sided)
  Vec3 above;    // where rays leaving on n's side start
  bool outside;  // the path arrived on the side the surface normal faces
  int depth;
  bool refractors_block;  // light through refractors arrives here as caustics instead
};

Color PathIntegrator::radiance(Ray ray, const PixelSampler& sampler) const {
  Path path{ray};
  Color radiance(0);
  bool caustics_pending = features_.photon_map;
  for (int depth = 0; depth < settings_.max_depth; ++depth) {
    Hit hit;
    if (!world_.intersect(path.ray, 0, kInfinity, hit,
                          static_cast<std::uint8_t>(path.skip | path.scattered))) {
      radiance += path.throughput * world_.escape_radiance(path.ray.d);
      break;
    }
    const Material m = world_.material_at(*hit.primitive, hit.point);
    if (!m.emission.is_black()) {
      radiance += path.throughput * m.emission * emission_weight(hit, path);
    }

    const bool outside = dot(path.ray.d, hit.normal) < 0;
    const Vec3 n = outside ? hit.normal : -hit.normal;
    // At the first diffuse vertex light through refracting surfaces arrives as caustics from
    // the photon map, so there shadow rays stop at them; deeper vertices keep POV-Ray's
    // tinted shadows, which are cheaper than a gather and not seen directly.
    const bool gather = kFullTransport && caustics_pending && !m.diffuse.is_black();
    if (gather) caustics_pending = false;
    const Vertex v{hit,        m,     world_.texture(*hit.primitive).finish,
                   path.ray.d, n,     spawn_origin(hit, n),
                   outside,    depth, gather};
    if (m.has_direct()) {
      sample_direct_light(v, sampler, path.throughput, radiance);
      if (gather) gather_caustics(v, path.throughput, radiance);
    }
    if (depth + 1 >= settings_.max_depth) break;

    const std::uint32_t dim = kFirstBounceDimension + kDimensionsPerBounce * depth;
    if (!sample_bounce(v, sampler, dim, path)) break;
    // Russian roulette once the path has lost energy (pbrt-v4's rule).
    const double t = path.throughput.max();
    if (depth >= 2 && t < 1) {
      const double q = std::max(0.0, 1 - t);
      if (sampler.get(dim + 4) < q) break;
      path.throughput = path.throughput / (1 - q);
    }
  }
  return radiance;
}

double PathIntegrator::emission_weight(const Hit& hit, const Path& path) const {
  if constexpr (kFullTransport) {
    if (features_.emitter_sampling && path.bounce_pdf > 0) {
      const double pa = emitters_.pdf_area(hit.primitive);
      if (pa > 0) {
        if (settings_.emitters == EmitterStrategy::LightOnly) return 0;
        const double pl = area_to_solid_angle(pa, path.bounce_from, hit.point, hit.normal);
        return power_heuristic(path.bounce_pdf, pl);
      }
    }
  }
  return 1;
}

void PathIntegrator::sample_direct_light(const Vertex& v, const PixelSampler& sampler,
                                         const Color& throughput, Color& radiance) const {
  // A point light of colour I gives irradiance pi * I * cos(theta), so with the Lambert
  // BRDF diffuse / pi the reflected radiance is diffuse * I * cos(theta): POV-Ray's
  // diffuse term (with its brilliance exponent on the cosine). The highlights are
  // POV-Ray's: phong I * phong * cos(alpha)^phong_size, specular with the half vector.
  const Material& m = v.m;
  const Vec3 mirrored = reflect(v.wi, v.n);
  for (std::size_t li = 0; li < world_.lights().size(); ++li) {
    const Light& light = world_.lights()[li];
    Vec3 target = light.position;
    if constexpr (kFullTransport) {
      if (features_.area_lights) {
        const auto dim = kAreaLightDimension + static_cast<std::uint32_t>(v.depth * 64 + li * 2);
        target = light.point(sampler.get(dim), sampler.get(dim + 1));
      }
    }
    const Vec3 to = target - v.hit.point;
    const double dist = length(to);
    if (dist == 0) continue;
    const Vec3 l = to / dist;
    const double cos_theta = dot(v.n, l);
    if (cos_theta <= 0) continue;
    // POV-Ray aims the light from its centre unless each point illuminates on its own.
    const double att = light.area_illumination
                           ? light.attenuation(l, dist)
                           : light.attenuation(normalize(light.position - v.hit.point), dist);
    if (att <= 0) continue;
    const double shade =
        v.finish.brilliance == 1 ? cos_theta : std::pow(cos_theta, v.finish.brilliance);
    Color f = m.diffuse * shade;
    if (!light.shadowless) {
      if (!m.phong.is_black()) {
        const double c = dot(mirrored, l);
        if (c > 0) f += m.phong * std::pow(c, m.phong_size);
      }
      if (!m.specular.is_black()) {
        const Vec3 half = normalize(l - v.wi);
        const double c = dot(half, v.n);
        if (c > 0) f += m.specular * std::pow(c, m.specular_exponent);
      }
    }
    if (f.is_black()) continue;
    const Color seen =
        light.shadowless ? Color(1) : world_.visibility(v.above, target, v.refractors_block);
    if (seen.is_black()) continue;
    radiance += throughput * f * light.color * seen * att;
  }
  if constexpr (kFullTransport) {
    if (features_.emitter_sampling && !m.diffuse.is_black()) {
      sample_emitter(v, sampler, throughput, radiance);
    }
  }
}

void PathIntegrator::sample_emitter(const Vertex& v, const PixelSampler& sampler,
                                    const Color& throughput, Color& radiance) const {
  // One point on one emitter, weighed against the diffuse bounce that could hit it.
  const std::uint32_t dim = kEmitterDimension + 4 * static_cast<std::uint32_t>(v.depth);
  const EmitterSample s =
      emitters_.sample(sampler.get(dim + 2), sampler.get(dim), sampler.get(dim + 1));
  const Vec3 to = s.point - v.hit.point;
  const double dist = length(to);
  if (!(dist > 0 && s.pdf_area > 0 && !s.emission.is_black())) return;
  const Vec3 l = to / dist;
  const double cos_theta = dot(v.n, l);
  const double pl = area_to_solid_angle(s.pdf_area, v.hit.point, s.point, s.normal);
  if (!(cos_theta > 0 && pl > 0)) return;
  const double pb = v.m.p_diffuse * cos_theta / kPi;
  const double weight = settings_.emitters == EmitterStrategy::Mis ? power_heuristic(pl, pb) : 1;
  // Stop just short of the emitter, so that it does not shadow itself: by more than the
  // sampled point's rounding, and a hair of the distance (scale-free).
  const Vec3 end = s.point - l * (rounding_gamma(16) * max_abs(s.point) + 1e-9 * dist);
  const Color seen = world_.visibility(v.above, end, v.refractors_block);
  if (seen.is_black()) return;
  radiance += throughput * v.m.diffuse * s.emission * seen * (cos_theta / kPi * weight / pl);
}

void PathIntegrator::gather_caustics(const Vertex& v, const Color& throughput,
                                     Color& radiance) const {
  radiance += throughput * v.m.diffuse * (photon_map_->irradiance(v.hit.point, v.n) / kPi);
}

bool PathIntegrator::sample_bounce(const Vertex& v, const PixelSampler& sampler, std::uint32_t dim,
                                   Path& path) const {
  const Material& m = v.m;
  Ray& ray = path.ray;
  path.bounce_pdf = 0;
  switch (choose_lobe(m, sampler.get(dim + 2))) {
    case Lobe::Diffuse:
      // Cosine sampling: BRDF * cos / pdf = diffuse.
      path.throughput *= m.diffuse / m.p_diffuse;
      ray = {v.above, sample_cosine_hemisphere(v.n, sampler.get(dim), sampler.get(dim + 1))};
      path.bounce_pdf = m.p_diffuse * std::max(0.0, dot(v.n, ray.d)) / kPi;
      path.bounce_from = v.hit.point;
      path.skip = 0;
      path.scattered = kNoRadiosity;
      return true;
    case Lobe::Mirror:
      path.throughput *= m.mirror / m.p_mirror;
      ray = {v.above, reflect(v.wi, v.n)};
      path.skip = kNoReflection;
      return true;
    case Lobe::Transmission: {
      if constexpr (!kFullTransport) return false;  // the stripped build: no transparency
      path.throughput *= m.transmission / m.p_transmission;
      if (m.ior == 1) {  // filter/transmit without refraction: the ray goes straight on
        ray.o = spawn_origin(v.hit, -v.n);
        return true;
      }
      path.skip = 0;
      const Refraction r = refract_dielectric(v.wi, v.n, v.outside ? 1 / m.ior : m.ior);
      if (sampler.get(dim + 3) < r.reflectance) {
        ray = {v.above, reflect(v.wi, v.n)};
      } else {
        ray = {spawn_origin(v.hit, -v.n), r.refracted};
      }
      return true;
    }
    case Lobe::None:
      break;  // the surface absorbs everything
  }
  return false;
}

Color PathIntegrator::sample(int x, int y, int sample) const {
  const PixelSampler sampler(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y),
                             static_cast<std::uint32_t>(sample), settings_.seed);
  double fx = x + sampler.get(0), fy = y + sampler.get(1);
  if constexpr (kFullTransport) {
    if (features_.pixel_filter) {
      fx = x + filter_.offset(sampler.get(0));
      fy = y + filter_.offset(sampler.get(1));
    }
  }
  const Camera& camera = world_.camera();
  double lens_u = 0.5, lens_v = 0.5;  // the lens centre, if there is a lens
  if constexpr (kFullTransport) {
    if (features_.lens) {
      lens_u = sampler.get(2);
      lens_v = sampler.get(3);
    }
  }
  const Ray ray = camera.generate(fx, fy, lens_u, lens_v);
  if (!Camera::covered(ray)) return Color(0);
  Color c = radiance(ray, sampler);
  if constexpr (kFullTransport) {
    if (features_.clamp) {
      const double peak = c.max();
      if (peak > settings_.clamp) c *= settings_.clamp / peak;
    }
  }
  return c;
}

}  // namespace dispatcher::builtin
