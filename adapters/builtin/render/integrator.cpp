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

// The frame of a shading normal, in which microfacet.h's lobes are written.
struct Frame {
  Vec3 s, t, n;
  explicit Frame(Vec3 normal) : n(normal) { orthonormal_basis(n, s, t); }
  Vec3 local(Vec3 w) const { return {dot(w, s), dot(w, t), dot(w, n)}; }
  Vec3 world(Vec3 w) const { return s * w.x + t * w.y + n * w.z; }
};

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
    features_.microfacet |= f == "microfacet";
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
  // After a diffuse or rough bounce (where the lights were sampled): no_radiosity objects
  // are passed over from then on.
  std::uint8_t scattered = 0;
  // The density (solid angle) of the bounce that sent `ray`; 0 after a camera ray or a
  // mirror or smooth glass bounce, where no emitter was sampled.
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
  bool rough;             // the material has GGX lobes
  bool rough_refraction;  // ... and a rough dielectric, which lets light in from behind

  // A ray leaving on n's side in direction d: spawn_ray(hit, n, d), its origin made once.
  Ray ray_above(Vec3 d) const { return {above, d, left_behind(hit, n, d)}; }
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
    Material m = world_.material_at(*hit.primitive, hit.point);
    if (!m.emission.is_black()) {
      radiance += path.throughput * m.emission * emission_weight(hit, path);
    }

    const bool outside = dot(path.ray.d, hit.normal) < 0;
    const Vec3 n = outside ? hit.normal : -hit.normal;
    const bool rough = kFullTransport && features_.microfacet && m.alpha > 0;
    if (rough && !m.mirror.is_black()) {
      // The diffuse base under a rough reflection gets what the reflection's Fresnel leaves
      // (POV-Ray's conserve_energy with the reflection at this angle).
      m.diffuse *= Color(1) - schlick(m.mirror, -dot(path.ray.d, n));
    }
    // At the first diffuse vertex light through refracting surfaces arrives as caustics from
    // the photon map, so there shadow rays stop at them; deeper vertices keep POV-Ray's
    // tinted shadows, which are cheaper than a gather and not seen directly.
    const bool gather = kFullTransport && caustics_pending && !m.diffuse.is_black();
    if (gather) caustics_pending = false;
    const Vertex v{hit,
                   m,
                   world_.texture(*hit.primitive).finish,
                   path.ray.d,
                   n,
                   spawn_origin(hit, n),
                   outside,
                   depth,
                   gather,
                   rough,
                   rough && m.p_transmission > 0 && m.ior != 1};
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
    const bool behind = cos_theta <= 0;  // only a rough dielectric lets that light in
    if (behind && !v.rough_refraction) continue;
    // POV-Ray aims the light from its centre unless each point illuminates on its own (l
    // is that direction already when the target is the centre: the same division).
    const bool centre = target.x == light.position.x && target.y == light.position.y &&
                        target.z == light.position.z;
    const double att = light.area_illumination || centre
                           ? light.attenuation(l, dist)
                           : light.attenuation(normalize(light.position - v.hit.point), dist);
    if (att <= 0) continue;
    Color f(0);
    if (!behind) {
      const double shade =
          v.finish.brilliance == 1 ? cos_theta : std::pow(cos_theta, v.finish.brilliance);
      f = m.diffuse * shade;
    }
    if (!light.shadowless && !behind) {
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
    // A point light gives irradiance pi * I * cos(theta) (the light convention).
    if (v.rough) f += rough_lobes(v, l).f * (kPi * std::abs(cos_theta));
    if (f.is_black()) continue;
    const Color seen = light.shadowless ? Color(1) : light_seen(v, behind, target);
    if (seen.is_black()) continue;
    radiance += throughput * f * light.color * seen * att;
  }
  if constexpr (kFullTransport) {
    if (features_.emitter_sampling && (!m.diffuse.is_black() || v.rough)) {
      sample_emitter(v, sampler, throughput, radiance);
    }
  }
}

Color PathIntegrator::light_seen(const Vertex& v, bool behind, Vec3 to) const {
  const Vec3 side = behind ? -v.n : v.n;
  const Vec3 from = behind ? spawn_origin(v.hit, side) : v.above;
  return world_.visibility(from, to, v.refractors_block, left_behind(v.hit, side, to - from));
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
  const bool behind = cos_theta <= 0;
  if (!((!behind || v.rough_refraction) && pl > 0)) return;
  const LobeValue rough = v.rough ? rough_lobes(v, l) : LobeValue{};
  if (behind && rough.f.is_black()) return;
  const double pb = v.m.p_diffuse * std::max(0.0, cos_theta) / kPi + rough.pdf;
  const double weight = settings_.emitters == EmitterStrategy::Mis ? power_heuristic(pl, pb) : 1;
  // Stop just short of the emitter, so that it does not shadow itself: by more than the
  // sampled point's rounding, and a hair of the distance (scale-free).
  const Vec3 end = s.point - l * (rounding_gamma(16) * max_abs(s.point) + 1e-9 * dist);
  const Color seen = light_seen(v, behind, end);
  if (seen.is_black()) return;
  if (!v.rough) {
    radiance += throughput * v.m.diffuse * s.emission * seen * (cos_theta / kPi * weight / pl);
    return;
  }
  const Color f = (behind ? Color(0) : v.m.diffuse / kPi) + rough.f;
  radiance += throughput * f * s.emission * seen * (std::abs(cos_theta) * weight / pl);
}

LobeValue PathIntegrator::rough_lobes(const Vertex& v, Vec3 l) const {
  const Frame frame(v.n);
  const Vec3 wo = frame.local(-v.wi), wi = frame.local(l);
  const Ggx ggx{v.m.alpha};
  LobeValue sum;
  if (v.m.p_mirror > 0) {
    const LobeValue r = rough_reflection(ggx, v.m.mirror, wo, wi);
    sum.f += r.f;
    sum.pdf += v.m.p_mirror * r.pdf;
  }
  if (v.rough_refraction) {
    const LobeValue t = rough_dielectric(ggx, v.outside ? v.m.ior : 1 / v.m.ior, wo, wi);
    sum.f += v.m.transmission * t.f;
    sum.pdf += v.m.p_transmission * t.pdf;
  }
  return sum;
}

double PathIntegrator::bounce_pdf(const Vertex& v, Vec3 l) const {
  const double diffuse = v.m.p_diffuse * std::max(0.0, dot(v.n, l)) / kPi;
  return v.rough ? diffuse + rough_lobes(v, l).pdf : diffuse;
}

bool PathIntegrator::sample_rough(const Vertex& v, bool transmission, const PixelSampler& sampler,
                                  std::uint32_t dim, Path& path) const {
  const Material& m = v.m;
  const Frame frame(v.n);
  const Vec3 wo = frame.local(-v.wi);
  const Ggx ggx{m.alpha};
  LobeSample s;
  const double u1 = sampler.get(dim), u2 = sampler.get(dim + 1);
  if (transmission) {
    const double eta = v.outside ? m.ior : 1 / m.ior;
    if (!sample_rough_dielectric(ggx, eta, wo, u1, u2, sampler.get(dim + 3), s)) return false;
    path.throughput *= m.transmission * s.weight / m.p_transmission;
    path.skip = 0;
  } else {
    if (!sample_rough_reflection(ggx, m.mirror, wo, u1, u2, s)) return false;
    path.throughput *= s.weight / m.p_mirror;
    path.skip = kNoReflection;
  }
  const Vec3 d = frame.world(s.wi);
  path.ray = s.wi.z > 0 ? v.ray_above(d) : spawn_ray(v.hit, -v.n, d);
  if (features_.emitter_sampling) {  // as for a diffuse bounce: only emitters' hits weigh it
    path.bounce_pdf = bounce_pdf(v, d);
    path.bounce_from = v.hit.point;
  }
  path.scattered = kNoRadiosity;
  return true;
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
  switch (choose_lobe(m, one_lobe(m) ? 0 : sampler.get(dim + 2))) {  // a draw only to choose
    case Lobe::Diffuse:
      // Cosine sampling: BRDF * cos / pdf = diffuse.
      path.throughput *= m.diffuse / m.p_diffuse;
      ray = v.ray_above(sample_cosine_hemisphere(v.n, sampler.get(dim), sampler.get(dim + 1)));
      if (features_.emitter_sampling) {  // only emitters' hits weigh the bounce's density
        path.bounce_pdf = bounce_pdf(v, ray.d);
        path.bounce_from = v.hit.point;
      }
      path.skip = 0;
      path.scattered = kNoRadiosity;
      return true;
    case Lobe::Mirror:
      if (v.rough) return sample_rough(v, false, sampler, dim, path);
      path.throughput *= m.mirror / m.p_mirror;
      ray = v.ray_above(reflect(v.wi, v.n));
      path.skip = kNoReflection;
      return true;
    case Lobe::Transmission: {
      if constexpr (!kFullTransport) return false;  // the stripped build: no transparency
      if (v.rough_refraction) return sample_rough(v, true, sampler, dim, path);
      path.throughput *= m.transmission / m.p_transmission;
      if (m.ior == 1) {  // filter/transmit without refraction: the ray goes straight on
        ray = spawn_ray(v.hit, -v.n, ray.d);
        return true;
      }
      path.skip = 0;
      const Refraction r = refract_dielectric(v.wi, v.n, v.outside ? 1 / m.ior : m.ior);
      if (sampler.get(dim + 3) < r.reflectance) {
        ray = v.ray_above(reflect(v.wi, v.n));
      } else {
        ray = spawn_ray(v.hit, -v.n, r.refracted);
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
