// Bounding volume hierarchy over the bounded primitives (infinite planes stay outside it).
// Built as a binary tree with binned SAH, then collapsed into an 8-wide tree whose nodes hold
// their children's boxes in float, rounded outwards, so two SSE slab tests check eight boxes
// (fewer levels than a binary or 4-wide tree: fewer dependent memory loads per ray).
// Triangles get a compact copy of their vertices in leaf order, so a leaf's triangles are
// tested from consecutive memory with the engine's own double-precision watertight test.
#pragma once

#include "adapters/builtin/geometry/shapes.h"

#include <immintrin.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace dispatcher::builtin {

// Slab test against a box in double; inv = 1 / direction (±inf components are fine, see
// shapes.h). The far distance is widened by (1 + 2 gamma(3)) so that rounding in the three
// operations per slab never culls a box the exact ray touches (pbrt-v4). The traversal uses
// its float form (WideNode); this one is the reference it is tested against.
inline bool hits_bounds(const Bounds& b, Vec3 o, Vec3 inv, double tmax) {
  constexpr double widen = 1 + 2 * rounding_gamma(3);
  double t0 = 0, t1 = tmax;
  for (int i = 0; i < 3; ++i) {
    double tn = (b.lo[i] - o[i]) * inv[i], tf = (b.hi[i] - o[i]) * inv[i];
    if (tn > tf) std::swap(tn, tf);
    tf *= widen;
    if (tn > t0) t0 = tn;
    if (tf < t1) t1 = tf;
    if (!(t0 <= t1)) return false;
  }
  return true;
}

// Up to eight children's boxes, by axis, in float (lo rounded down, hi up). An unused slot
// has an empty box (lo = +inf, hi = -inf) and is left out of `used` (a ray from beyond the
// float range would turn its slab distances into NaN, which the test ignores).
struct alignas(64) WideNode {
  static constexpr int kWidth = 8;
  float lo[3][kWidth], hi[3][kWidth];
  std::uint32_t child[kWidth] = {};  // interior child: node index; leaf: first primitive
  std::uint16_t count[kWidth] = {};  // primitives in a leaf child; 0: an interior child
  std::uint8_t used = 0;             // bit i: slot i holds a child
};

// The per-ray constants of the float slab test.
struct RayBoxTest {
  explicit RayBoxTest(const Ray& ray);
  // Which of a node's boxes the ray enters before `limit` (box_test_limit), as a bit mask;
  // their entry distances in tnear.
  int hits(const WideNode& node, __m128 limit, float tnear[WideNode::kWidth]) const;
  __m128 inv[3];
  __m128 near_origin[3], far_origin[3];  // the ray origin rounded so that entry errs early
  int near_plane[3];                     // 0: the near plane is lo (positive direction), 1: hi
};

// The nearest float at or above x, and at or below x: boxes and distances rounded outwards.
// (The next float is one step of the bit pattern; inline, as the traversal calls it often.)
// Written as masks, not branches: the traversal rounds six of these per ray, and whether a
// value rounds up or down is a coin toss the branch predictor loses.
inline float round_up(double x) {
  const float f = static_cast<float>(x);
  const std::uint32_t bits = std::bit_cast<std::uint32_t>(f);
  // One step towards +inf: +1 for a positive float, -1 for a negative one, ±0 to denorm_min.
  const std::uint32_t zero = 0u - static_cast<std::uint32_t>((bits << 1) == 0);
  const std::uint32_t step = ((bits + 1 - ((bits >> 31) << 1)) & ~zero) | (1u & zero);
  const std::uint32_t below = 0u - static_cast<std::uint32_t>(f < x);  // false for NaN
  return std::bit_cast<float>((step & below) | (bits & ~below));
}
inline float round_down(double x) { return -round_up(-x); }

// (1 + 2 gamma(3)) for float, rounded up: see hits_bounds.
constexpr float kWidenFloat = 1.00000048f;
// A ray's tmax as RayBoxTest compares it: in float, rounded up and widened like the far
// distances, since a computed entry distance may come out high by as much.
inline float box_test_limit(double tmax) { return round_up(tmax * kWidenFloat); }

class BVH {
public:
  // Builds over `bounds` (one per primitive) and returns in `order` the primitive indices in
  // leaf order: the caller stores its primitives in that order so leaves index them directly.
  void build(const std::vector<Bounds>& bounds, std::vector<std::uint32_t>& order);
  // The most memory build and store_primitives take for n primitives, in bytes (counted before
  // building: the engine's memory limit refuses a scene whose BVH would not fit).
  static std::uint64_t bytes_for(std::uint64_t n);
  // Keeps a compact copy of the triangles among `leaf_order` (the primitives in leaf order)
  // and every primitive's flags, for intersect() and flags().
  void store_primitives(std::span<const Primitive> leaf_order);

  bool empty() const { return nodes_.empty(); }
  const std::vector<WideNode>& nodes() const { return nodes_; }

  // Calls hit(index, tmax) for every primitive whose leaf the ray reaches before tmax, nearer
  // leaves first. hit returns true to stop early (shadow rays) and may lower tmax.
  template <class Hit>
  void traverse(const Ray& ray, double& tmax, Hit&& hit) const {
    walk<true>(ray, tmax, hit);
  }
  // The same in whatever order the tree gives, for queries that stop at any hit (shadow
  // rays): sorting children by distance only pays when the nearest hit is wanted.
  template <class Hit>
  void traverse_any(const Ray& ray, double& tmax, Hit&& hit) const {
    walk<false>(ray, tmax, hit);
  }

  // Primitive `index` (leaf order), which is `p`: triangles are tested from the compact copy
  // without reading `p`; anything else through builtin::intersect.
  // (flatten: the triangle test is inlined here, its vertices loaded straight into registers.)
  [[gnu::flatten]] double intersect(std::uint32_t index, const Primitive& p, const Geometry& g,
                                    const Ray& r, double tmin, double tmax,
                                    const Primitive** leaf = nullptr) const {
    if (flags_[index] & kTriangleSlot) {
      if (leaf) *leaf = &p;
      const TriangleVertices& v = triangles_[index];
      return intersect_triangle(v.a, v.b, v.c, r.o, r.d, tmin, tmax);
    }
    return builtin::intersect(p, g, r, tmin, tmax, leaf);
  }
  // The flags of primitive `index` (leaf order), as in Primitive::flags.
  std::uint8_t flags(std::uint32_t index) const { return flags_[index] & ~kTriangleSlot; }

private:
  template <bool kNearestFirst, class Hit>
  void walk(const Ray& ray, double& tmax, Hit& hit) const;

  struct TriangleVertices {
    Vec3 a, b, c;
  };
  static constexpr std::uint8_t kTriangleSlot = 0x80;  // beside the Primitive flags

  std::vector<WideNode> nodes_;
  std::vector<TriangleVertices> triangles_;  // leaf order; unused for other primitives
  std::vector<std::uint8_t> flags_;          // leaf order
};

inline int RayBoxTest::hits(const WideNode& node, __m128 limit,
                            float tnear[WideNode::kWidth]) const {
  const __m128 widen = _mm_set1_ps(kWidenFloat);
  const float* planes[2] = {&node.lo[0][0], &node.hi[0][0]};
  int mask = 0;
  for (int half = 0; half < WideNode::kWidth; half += 4) {
    __m128 t0 = _mm_setzero_ps(), t1 = limit;
    for (int a = 0; a < 3; ++a) {
      const __m128 n = _mm_load_ps(planes[near_plane[a]] + WideNode::kWidth * a + half);
      const __m128 f = _mm_load_ps(planes[1 - near_plane[a]] + WideNode::kWidth * a + half);
      const __m128 tn = _mm_mul_ps(_mm_sub_ps(n, near_origin[a]), inv[a]);
      const __m128 tf = _mm_mul_ps(_mm_mul_ps(_mm_sub_ps(f, far_origin[a]), inv[a]), widen);
      // max/min return their second operand when the first is NaN (0 * inf): ignored.
      t0 = _mm_max_ps(tn, t0);
      t1 = _mm_min_ps(tf, t1);
    }
    _mm_storeu_ps(tnear + half, t0);
    mask |= _mm_movemask_ps(_mm_cmple_ps(t0, t1)) << half;
  }
  return mask & node.used;
}

template <bool kNearestFirst, class Hit>
void BVH::walk(const Ray& ray, double& tmax, Hit& hit) const {
  if (nodes_.empty()) return;
  const RayBoxTest test(ray);
  struct Entry {
    std::uint32_t ref;
    std::uint32_t count;  // 0: ref is a node; otherwise a leaf of `count` primitives at ref
    float tnear;
  };
  // The binary tree is at most ~80 levels deep (kMaxDepth, then splits of huge leaves), and
  // each wide level pushes at most 7 entries more than it pops.
  Entry stack[80 * (WideNode::kWidth - 1) + 1];
  int top = 0;
  stack[top++] = {0, 0, 0.0f};
  float limit = box_test_limit(tmax);
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.tnear > limit) continue;  // tmax came down since this entry was pushed
    if (e.count > 0) {
      for (std::uint32_t i = 0; i < e.count; ++i) {
        if (hit(e.ref + i, tmax)) return;
      }
      limit = box_test_limit(tmax);
      continue;
    }
    const WideNode& node = nodes_[e.ref];
    float t[WideNode::kWidth];
    int mask = test.hits(node, _mm_set1_ps(limit), t);
    if (mask == 0) continue;
    // Push the hit children (sorted farthest first, so the nearest is taken next).
    const int base = top;
    for (; mask; mask &= mask - 1) {
      const int c = __builtin_ctz(mask);
      const float tc = t[c];
      int k = top++;
      while (kNearestFirst && k > base && stack[k - 1].tnear < tc) {
        stack[k] = stack[k - 1];
        --k;
      }
      stack[k].ref = node.child[c];
      stack[k].count = node.count[c];
      stack[k].tnear = tc;
      // Start loading what the entry points to: on large scenes most time is memory latency.
      // (Leaves of other shapes have no triangle record: nothing to load for them.)
      const std::size_t i = node.child[c];
      const char* next = node.count[c] ? (i < triangles_.size()
                                              ? reinterpret_cast<const char*>(triangles_.data() + i)
                                              : nullptr)
                                       : reinterpret_cast<const char*>(nodes_.data() + i);
      if (next) {
        _mm_prefetch(next, _MM_HINT_T0);
        _mm_prefetch(next + 64, _MM_HINT_T0);
      }
    }
  }
}

}  // namespace dispatcher::builtin
