// The path model: path tracing with next-event estimation. POV-Ray's lights (point, spot,
// area) are invisible to rays, as in POV-Ray, so they are only ever sampled: one shadow ray
// per light at every vertex with a diffuse or highlight term. Emitting shapes that can be
// sampled by area (emitters.h) are sampled too, and where a diffuse bounce hits one its
// emission is weighed against that sampling with the power heuristic (multiple importance
// sampling). Rough (GGX) surfaces are sampled by the lights and the emitters too, weighed the
// same way (microfacet.h). Caustics come from a photon map (photon_map.h). Russian roulette ends
// paths that carry little; a thin lens gives depth of field. Only what the scene uses is switched
// on (TransportFeatures).
#pragma once

#include "adapters/builtin/render/emitters.h"
#include "adapters/builtin/render/microfacet.h"
#include "adapters/builtin/render/photon_map.h"
#include "adapters/builtin/render/sampling.h"
#include "adapters/builtin/render/transport_features.h"
#include "adapters/builtin/render/world.h"

#include <cstdint>
#include <memory>

namespace dispatcher::builtin {

// Random dimensions of one sample: 0-1 the position in the pixel, 2-3 the lens, then
// kDimensionsPerBounce for each vertex of the path. Two-dimensional draws start on an even
// dimension, so they take one stratified pair of the sampler (sampling.h).
constexpr std::uint32_t kFirstBounceDimension = 4;
constexpr std::uint32_t kDimensionsPerBounce = 6;  // direction (2), lobe, Fresnel, roulette
// Points on area lights: 2 per light (at most 32 lights) and vertex, far from the others.
constexpr std::uint32_t kAreaLightDimension = 1u << 20;
// Emitter samples: 4 per vertex (the point on it, which emitter, one unused).
constexpr std::uint32_t kEmitterDimension = 1u << 21;

// How emitting shapes are estimated. Mis is the engine's; the others exist to compare with.
enum class EmitterStrategy { Mis, LightOnly, BsdfOnly };

struct TransportSettings {
  int max_depth = 8;           // vertices per path (1: direct light only)
  double clamp = 0;            // > 0: no sample brighter than this (its largest channel)
  double pixel_filter = 0;     // Cycles' Blackman-Harris filter_width; 0: box filter
  long long photons = 200000;  // caustic photons shot; 0: no photon map
  double photon_radius = 0;    // 0: from the photons' spread
  std::uint64_t seed = 0;
  int threads = 1;  // for building the photon map
  EmitterStrategy emitters = EmitterStrategy::Mis;
};

class PathIntegrator {
public:
  // Reads what the scene uses and builds only that (the photon map when a caustic can form:
  // `given` when it was built elsewhere, for this world and these settings).
  PathIntegrator(const World& world, const TransportSettings& settings,
                 std::unique_ptr<PhotonMap> given = nullptr);

  const TransportFeatures& features() const { return features_; }
  const PhotonMap* photon_map() const { return photon_map_.get(); }
  const EmitterSet& emitters() const { return emitters_; }

  // Radiance arriving along `ray`.
  Color radiance(Ray ray, const PixelSampler& sampler) const;
  // One sample of pixel (x, y): its place in the pixel (the pixel filter), camera ray, path,
  // firefly clamp.
  Color sample(int x, int y, int sample) const;

private:
  struct Path;
  struct Vertex;
  // The steps of radiance(). Those that gather light add their terms to `radiance` one by
  // one, each as throughput * term: the order of that sum is part of the image.
  // The weight of an emitter that the path hit, against sampling it from the last vertex.
  double emission_weight(const Hit& hit, const Path& path) const;
  // pbrt-v4's SampleLd: a shadow ray to every light, then one emitter sample.
  void sample_direct_light(const Vertex& v, const PixelSampler& sampler, const Color& throughput,
                           Color& radiance) const;
  void sample_emitter(const Vertex& v, const PixelSampler& sampler, const Color& throughput,
                      Color& radiance) const;
  void gather_caustics(const Vertex& v, const Color& throughput, Color& radiance) const;
  // What of the light leaving point `to` reaches v: the shadow ray from v's side facing n
  // (the other side, `behind`: light a rough dielectric lets in).
  Color light_seen(const Vertex& v, bool behind, Vec3 to) const;
  // The next ray of the path from the lobe that scatters it; false when the surface absorbs it.
  bool sample_bounce(const Vertex& v, const PixelSampler& sampler, std::uint32_t dim,
                     Path& path) const;
  // A rough surface's GGX lobes toward direction l: their BSDF and their density of sampling
  // l, each weighed by the probability of choosing it.
  LobeValue rough_lobes(const Vertex& v, Vec3 l) const;
  // The density of sampling direction l at v by any lobe (what MIS weighs emitters against).
  double bounce_pdf(const Vertex& v, Vec3 l) const;
  // The rough mirror or transmission lobe's next ray.
  bool sample_rough(const Vertex& v, bool transmission, const PixelSampler& sampler,
                    std::uint32_t dim, Path& path) const;

  const World& world_;
  TransportSettings settings_;
  TransportFeatures features_;
  EmitterSet emitters_;
  PixelFilter filter_;
  std::unique_ptr<PhotonMap> photon_map_;
};

}  // namespace dispatcher::builtin
