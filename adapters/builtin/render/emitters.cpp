#include "adapters/builtin/render/emitters.h"

#include "adapters/builtin/render/sampling.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace dispatcher::builtin {

namespace {

// Surface area of a shape a point can be drawn on uniformly; 0 for any other shape.
double sampleable_area(const Primitive& p) {
  switch (p.type) {
    case ShapeType::Sphere:
      return 4 * std::numbers::pi * p.radius * p.radius;
    case ShapeType::Triangle:
    case ShapeType::SmoothTriangle:
      return 0.5 * length(cross(p.b - p.a, p.c - p.a));
    case ShapeType::Box:
      return Bounds{p.a, p.b}.surface_area();
    case ShapeType::Disc:
      if (p.transform >= 0) return 0;
      return std::numbers::pi * (p.radius * p.radius - p.radius2 * p.radius2);
    default:
      return 0;
  }
}

bool glows(const Finish& f, Color ambient_light) {
  return f.emission.max() > 0 || (f.ambient * ambient_light).max() >= kSampledAmbient;
}

}  // namespace

EmitterSet::EmitterSet(const World& world) : world_(&world) {
  std::vector<double> weights;
  for (const auto* list : {&world.bounded_primitives(), &world.unbounded_primitives()}) {
    for (const Primitive& p : *list) {
      if (p.type == ShapeType::Csg || (p.flags & kNoRadiosity)) continue;
      const TextureRecord& t = world.texture(p);
      if (!glows(t.finish, world.ambient_light())) continue;
      const double area = sampleable_area(p);
      if (!(area > 0) || !std::isfinite(area)) continue;
      // Choose by power; a patterned emitter by its material at one point, good enough to
      // spread the samples (the estimate stays unbiased for any choice probabilities).
      const Color e = world.material_at(p, p.a).emission;
      const double w = area * std::max(e.average(), 1e-6);
      index_[&p] = emitters_.size();
      emitters_.push_back({&p, area});
      weights.push_back(w);
    }
  }
  double total = 0;
  for (double w : weights) total += w;
  double running = 0;
  for (double w : weights) {
    running += w;
    cdf_.push_back(running / total);
    choice_pdf_.push_back(w / total);
  }
  if (!cdf_.empty()) cdf_.back() = 1;
}

Vec3 EmitterSet::point_on(const Emitter& e, double u1, double u2, Vec3& normal) const {
  const Primitive& p = *e.primitive;
  switch (p.type) {
    case ShapeType::Sphere: {
      const double z = 1 - 2 * u1, r = std::sqrt(std::max(0.0, 1 - z * z));
      const double phi = 2 * std::numbers::pi * u2;
      normal = {r * std::cos(phi), r * std::sin(phi), z};
      return p.a + normal * p.radius;
    }
    case ShapeType::Triangle:
    case ShapeType::SmoothTriangle: {
      const double s = std::sqrt(u1);  // uniform barycentrics
      const double b0 = 1 - s, b1 = u2 * s;
      normal = normalize(cross(p.b - p.a, p.c - p.a));
      return p.a * b0 + p.b * b1 + p.c * (1 - b0 - b1);
    }
    case ShapeType::Box: {
      // Pick a face by area with u1, reuse what is left of u1 as one coordinate on it.
      const Vec3 e3 = p.b - p.a;
      const double areas[3] = {e3.y * e3.z, e3.x * e3.z, e3.x * e3.y};
      const double total = 2 * (areas[0] + areas[1] + areas[2]);
      double u = u1 * total;
      for (int axis = 0; axis < 3; ++axis) {
        for (int side = 0; side < 2; ++side) {
          if (u < areas[axis] || (axis == 2 && side == 1)) {
            const double v = std::clamp(areas[axis] > 0 ? u / areas[axis] : 0.0, 0.0, 1.0);
            const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
            Vec3 q = p.a;
            q[axis] = side ? p.b[axis] : p.a[axis];
            q[a1] = p.a[a1] + v * e3[a1];
            q[a2] = p.a[a2] + u2 * e3[a2];
            normal = Vec3(0);
            normal[axis] = side ? 1 : -1;
            return q;
          }
          u -= areas[axis];
        }
      }
      return p.a;  // not reached
    }
    case ShapeType::Disc: {
      // Uniform over the ring between the hole and the rim.
      const double r =
          std::sqrt(p.radius2 * p.radius2 + u1 * (p.radius * p.radius - p.radius2 * p.radius2));
      const double phi = 2 * std::numbers::pi * u2;
      normal = normalize(p.b);
      Vec3 s, t;
      orthonormal_basis(normal, s, t);
      return p.a + (s * std::cos(phi) + t * std::sin(phi)) * r;
    }
    default:
      normal = Vec3(0, 1, 0);
      return p.a;
  }
}

EmitterSample EmitterSet::sample(double u0, double u1, double u2) const {
  EmitterSample s;
  if (emitters_.empty()) return s;
  const std::size_t i = std::min<std::size_t>(
      std::lower_bound(cdf_.begin(), cdf_.end(), u0) - cdf_.begin(), emitters_.size() - 1);
  const Emitter& e = emitters_[i];
  s.point = point_on(e, u1, u2, s.normal);
  s.emission = world_->material_at(*e.primitive, s.point).emission;
  s.pdf_area = choice_pdf_[i] / e.area;
  return s;
}

double EmitterSet::pdf_area(const Primitive* leaf) const {
  const auto it = index_.find(leaf);
  if (it == index_.end()) return 0;
  return choice_pdf_[it->second] / emitters_[it->second].area;
}

}  // namespace dispatcher::builtin
