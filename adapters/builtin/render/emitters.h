// Emitting shapes that next-event estimation samples by area (for multiple importance
// sampling with the BSDF). The sampled set is the shapes whose finish has an explicit
// `emission` > 0 or an ambient glow of at least kSampledAmbient (lamps written as
// `ambient 1`), among the shapes a point can be drawn on uniformly: spheres, boxes,
// triangles (mesh triangles too) and untransformed discs. Other glowing surfaces (the default
// `ambient 0.1`, emitting CSG or transformed shapes) are only found by paths that hit them,
// with full weight, which keeps the estimate unbiased.
#pragma once

#include "adapters/builtin/render/world.h"

#include <unordered_map>
#include <vector>

namespace dispatcher::builtin {

constexpr double kSampledAmbient = 0.5;

// A point drawn on an emitter.
struct EmitterSample {
  Vec3 point, normal;
  Color emission;       // radiance leaving the point (both sides: surfaces are two-sided)
  double pdf_area = 0;  // of choosing this point, per unit area, emitter choice included
};

class EmitterSet {
public:
  EmitterSet() = default;
  explicit EmitterSet(const World& world);

  bool empty() const { return emitters_.empty(); }
  std::size_t size() const { return emitters_.size(); }
  // u0 chooses the emitter (by power), u1 and u2 the point on it.
  EmitterSample sample(double u0, double u1, double u2) const;
  // Per-area density with which sample() draws points of `leaf`, 0 if it is not in the set.
  double pdf_area(const Primitive* leaf) const;

private:
  struct Emitter {
    const Primitive* primitive;
    double area;
  };
  Vec3 point_on(const Emitter& e, double u1, double u2, Vec3& normal) const;

  const World* world_ = nullptr;
  std::vector<Emitter> emitters_;
  std::vector<double> cdf_;         // of choosing each emitter, by area * mean emission
  std::vector<double> choice_pdf_;  // probability of each emitter
  std::unordered_map<const Primitive*, std::size_t> index_;
};

// Solid-angle density at `from` of an area density at `point` with normal `normal`.
inline double area_to_solid_angle(double pdf_area, Vec3 from, Vec3 point, Vec3 normal) {
  const Vec3 d = point - from;
  const double d2 = dot(d, d);
  const double c = std::abs(dot(normal, d)) / std::sqrt(d2);
  return c > 0 ? pdf_area * d2 / c : 0;
}

}  // namespace dispatcher::builtin
