// Bounding volume hierarchy over the bounded primitives (infinite planes stay outside it),
// built with binned SAH and stored as a flat array in depth-first order: a node's first
// child follows it, the second child is at second_child.
#pragma once

#include <cstdint>
#include <vector>

#include "adapters/builtin/shapes.h"

namespace dispatcher::builtin {

struct BVHNode {
  Bounds bounds;
  std::uint32_t offset = 0;  // leaf: first primitive; interior: index of the second child
  std::uint16_t count = 0;   // primitives in a leaf; 0 for an interior node
  std::uint8_t axis = 0;     // split axis, to visit the nearer child first
};

class BVH {
public:
  // Builds over `bounds` (one per primitive) and returns in `order` the primitive indices in
  // leaf order: the caller stores its primitives in that order so leaves index them directly.
  void build(const std::vector<Bounds>& bounds, std::vector<std::uint32_t>& order);

  bool empty() const { return nodes_.empty(); }
  const std::vector<BVHNode>& nodes() const { return nodes_; }

  // Calls hit(index, tmax) for every primitive whose leaf the ray reaches before tmax, nearer
  // leaves first. hit returns true to stop early (shadow rays) and may lower tmax.
  template <class Hit>
  void traverse(const Ray& ray, double& tmax, Hit&& hit) const;

private:
  std::vector<BVHNode> nodes_;
};

// Slab test against a node; inv = 1 / direction (±inf components are fine, see shapes.h).
inline bool hits_bounds(const Bounds& b, Vec3 o, Vec3 inv, double tmax) {
  double t0 = 0, t1 = tmax;
  for (int i = 0; i < 3; ++i) {
    double tn = (b.lo[i] - o[i]) * inv[i], tf = (b.hi[i] - o[i]) * inv[i];
    if (tn > tf) std::swap(tn, tf);
    tf *= 1 + 2 * rounding_gamma(3);  // conservative: a grazing ray never skips a node (pbrt-v4)
    if (tn > t0) t0 = tn;
    if (tf < t1) t1 = tf;
    if (!(t0 <= t1)) return false;
  }
  return true;
}

template <class Hit>
void BVH::traverse(const Ray& ray, double& tmax, Hit&& hit) const {
  if (nodes_.empty()) return;
  const Vec3 inv(1 / ray.d.x, 1 / ray.d.y, 1 / ray.d.z);
  const bool negative[3] = {inv.x < 0, inv.y < 0, inv.z < 0};
  std::uint32_t stack[64];
  int top = 0;
  std::uint32_t current = 0;
  for (;;) {
    const BVHNode& node = nodes_[current];
    if (hits_bounds(node.bounds, ray.o, inv, tmax)) {
      if (node.count > 0) {
        for (std::uint32_t i = 0; i < node.count; ++i) {
          if (hit(node.offset + i, tmax)) return;
        }
        if (top == 0) return;
        current = stack[--top];
      } else if (negative[node.axis]) {
        stack[top++] = current + 1;
        current = node.offset;
      } else {
        stack[top++] = node.offset;
        current = current + 1;
      }
    } else {
      if (top == 0) return;
      current = stack[--top];
    }
  }
}

}  // namespace dispatcher::builtin
