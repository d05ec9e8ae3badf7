// The world's top-level triangles traced by Embree, every hit decided by the engine's own
// double-precision watertight test (shapes.h), so rays keep the guarantees of the engine's
// BVH: watertight meshes, no re-hit of the surface a ray leaves, error-bounded hit records.
//
// Embree only proposes candidates. It traces float copies of the triangles grown in their
// planes by `grow` beyond every edge, far more than its float rounding can move a ray
// (a few float steps of the coordinates), so every triangle the double test would hit is
// among them; a filter decides each and keeps only the double test's hits. Where Embree's
// float hit lies `grow` inside the triangle itself and far inside the ray's interval, on a
// ray that does not graze the surface, its rounding cannot change the answer: the filter keeps
// it without reading the triangle, and the double test runs once, on the hit Embree returns
// (none for a shadow ray). (Embree's float test alone is watertight across edges but lets
// rays through vertices: a ray aimed at a vertex of a closed mesh escapes about once in a
// thousand.) Triangles with a corner sharper
// than about 2.6 degrees would grow into long spikes, and triangles far smaller than their
// distance from the origin are not held well by floats: they stay in the engine's BVH.
// Embree's ray starts where the exact ray enters the grown triangles' box (a little before),
// so its rounding is that of the mesh's coordinates however far the origin is.
#pragma once

#include "adapters/builtin/geometry/shapes.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace dispatcher::builtin {

// What the filter knows of the triangles of one Embree geometry without reading them: where
// they start in the engine's list, their flags, and the barycentric coordinate (on the grown
// copy) above which a point lies at least `grow` inside the triangle itself.
struct EmbreeGroup {
  std::size_t first = 0;
  std::uint8_t flags = 0;
  float inside = 2;  // 2: none (a triangle too thin for that margin)
};

class EmbreeTriangles {
public:
  // Fewer top-level triangles than this stay in the engine's own BVH: below it, one tree for
  // everything beats two traversals per ray.
  static constexpr std::size_t kMinTriangles = 4096;

  EmbreeTriangles() = default;
  ~EmbreeTriangles();
  EmbreeTriangles(const EmbreeTriangles&) = delete;
  EmbreeTriangles& operator=(const EmbreeTriangles&) = delete;

  // Whether this build of Embree can do it (filter functions, triangles).
  static bool available();
  // Whether a triangle can be traced here, in a mesh whose largest coordinate is `largest`:
  // no corner sharper than about 2.6 degrees, and no edge shorter than 2^10 float steps of
  // `largest` (a float copy of a triangle far smaller than its distance from the origin
  // would tilt by its rounding, and a ray grazing it could then pass another grown copy).
  static bool takes(const Primitive& p, double largest);
  // The largest coordinate of the triangle p.
  static double largest(const Primitive& p) {
    return std::max({max_abs(p.a), max_abs(p.b), max_abs(p.c)});
  }
  // Over `triangles` (Triangle or SmoothTriangle leaves in world space, all taken by
  // takes(p, largest), which must stay where they are while this traces them), which it
  // reorders: by flags and shape, one Embree geometry for each, so that the filter keeps most
  // hits from Embree's float hit alone, without reading the triangle. Throws
  // dispatcher::Error when Embree fails (out of memory).
  void build(Primitive* triangles, std::size_t count, double largest);
  bool empty() const { return scene_ == nullptr; }

  // The nearest triangle hit in (tmin, tmax) among those that have none of the `skip` flags
  // and all of the `need` flags: its index with tmax lowered to its distance and its crossing
  // (from cross_triangle) in `crossing`, or -1.
  std::int64_t nearest(const Ray& r, double tmin, double& tmax, std::uint8_t skip,
                       std::uint8_t need, TriangleCrossing& crossing) const;
  std::int64_t nearest(const Ray& r, double tmin, double& tmax, std::uint8_t skip,
                       std::uint8_t need = 0) const {
    TriangleCrossing x;
    return nearest(r, tmin, tmax, skip, need, x);
  }
  // Whether any such triangle is hit in (tmin, tmax).
  bool any(const Ray& r, double tmin, double tmax, std::uint8_t skip, std::uint8_t need = 0) const;

  // For tests: with checking on, every candidate the filter decides without the double test
  // (kept from Embree's float hit alone, or passed over as the triangle a ray leaves) is
  // decided by the double test as well, and counted (fast), and counted again (wrong) when
  // the answers differ. Turning it on or off clears the counts.
  struct FastChecks {
    std::uint64_t fast = 0, wrong = 0;
  };
  static void check_fast_decisions(bool on);
  static FastChecks fast_checks();

  // What Embree keeps for n triangles, as the engine's memory limit counts it (its vertices
  // and indices, and its BVH's nodes and triangle leaves, generously).
  static std::uint64_t bytes_for(std::uint64_t n) { return n * 160; }

private:
  struct Window;
  // Where Embree's ray for r starts (s along r) and the part of (tmin, tmax) it covers;
  // false when r misses the triangles' box there.
  bool window(const Ray& r, double tmin, double tmax, Window& w) const;

  void* scene_ = nullptr;  // RTCScene (Embree's types stay out of this header)
  const Primitive* triangles_ = nullptr;
  std::vector<EmbreeGroup> groups_;  // by Embree geometry id
  Bounds box_;                       // of the grown triangles
  double grow_ = 0;                  // how far each triangle grows beyond its edges
};

}  // namespace dispatcher::builtin
