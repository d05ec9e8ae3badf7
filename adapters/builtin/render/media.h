// Participating media in the classic model: POV-Ray 3.7's integration along a ray segment of
// the emission, absorption and light scattered by media (an interior's or the atmosphere's),
// sampled by its methods 1 (random), 2 (stratified, jittered) and 3 (adaptive).
#pragma once

#include "adapters/builtin/geometry/shapes.h"
#include "adapters/builtin/render/patterns.h"
#include "adapters/builtin/sdl/scene.h"

#include <cstdint>
#include <vector>

namespace dispatcher::builtin {

struct Light;

// A media placed in the world: its densities read through `to_pattern` (world -> pattern).
struct MediaRecord {
  MediaSpec spec;
  std::vector<Matrix34> to_pattern;  // one per density
  Color extinction;                  // absorption + extinction * scattering
  // POV-Ray's thresholds of the sample variance (methods 1 and 2 with more samples allowed
  // than required): after n samples, the n-th entry.
  std::vector<double> sample_threshold;
  // spec in world space: `place` maps the media's space (where its densities were given)
  // to world space.
  MediaRecord(const MediaSpec& spec, const Transform& place);
  // The product of the densities' colours at world point p (1 without any).
  Color density(Vec3 p, const ColorSpace& space) const;
  bool constant() const { return spec.density.empty(); }
};

// What the integration asks of the tracer.
class MediaTracer {
public:
  virtual ~MediaTracer() = default;
  // The light of `light` reaching world point p along the viewing ray's interiors: its colour
  // attenuated (spotlight cone, fading) and shadowed; black when it brings none.
  virtual Color light_at(const Light& light, Vec3 p) = 0;
  virtual double random() = 0;
};

// POV-Ray's ComputeMedia for the segment of `ray` (unit direction) from its origin to
// `depth`: what is seen of `colour` at the segment's end through every media of `media` at
// once (their emission and scattering added, their extinction applied). `lights` null: a
// shadow ray, which sees only extinction.
Color through_media(const std::vector<const MediaRecord*>& media, const Ray& ray, double depth,
                    Color colour, const std::vector<Light>* lights, const ColorSpace& space,
                    MediaTracer& tracer);

// The inverse of the complemented chi-square distribution with `dof` degrees of freedom: the
// x beyond which lies probability `p` (POV-Ray's chdtri, for the sample thresholds).
double chi_square_inverse(double dof, double p);

}  // namespace dispatcher::builtin
