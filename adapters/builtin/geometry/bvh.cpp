#include "adapters/builtin/geometry/bvh.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <numeric>

namespace dispatcher::builtin {

static_assert(kWidenFloat >= 1 + 2 * gamma_bound(3, FLT_EPSILON / 2),
              "RayBoxTest::hits widens the far distance by at least 1 + 2 gamma(3)");

namespace {

// The binary tree the builder makes, before it is collapsed into WideNodes.
struct BVHNode {
  Bounds bounds;
  std::uint32_t offset = 0;  // leaf: first primitive; interior: index of the second child
  std::uint16_t count = 0;   // primitives in a leaf; 0 for an interior node
};

constexpr int kBins = 16;
constexpr int kMaxLeaf = 4;
constexpr int kMaxDepth = 60;  // the traversal stack holds 64 entries

struct Builder {
  const std::vector<Bounds>& bounds;
  std::vector<Vec3> centroids;
  std::vector<std::uint32_t>& order;  // permuted in place, range by range
  std::vector<BVHNode>& nodes;

  std::uint32_t build(std::uint32_t begin, std::uint32_t end, int depth) {
    const std::uint32_t index = static_cast<std::uint32_t>(nodes.size());
    nodes.emplace_back();
    Bounds box, cbox;
    for (std::uint32_t i = begin; i < end; ++i) {
      box.extend(bounds[order[i]]);
      cbox.extend(centroids[order[i]]);
    }
    nodes[index].bounds = box;
    const std::uint32_t n = end - begin;
    auto make_leaf = [&] {
      nodes[index].offset = begin;
      nodes[index].count = static_cast<std::uint16_t>(n);
      return index;
    };
    if (n <= 1) return make_leaf();

    // Split axis: the widest extent of the centroids.
    const Vec3 extent = cbox.hi - cbox.lo;
    int axis = 0;
    if (extent.y > extent[axis]) axis = 1;
    if (extent.z > extent[axis]) axis = 2;
    if (!(extent[axis] > 0)) {
      if (n <= kMaxLeaf) return make_leaf();
      return split_middle(index, begin, end, axis, depth);  // all centroids coincide
    }

    // Binned SAH: cost of splitting after each bin boundary.
    struct Bin {
      Bounds b;
      std::uint32_t count = 0;
    };
    Bin bins[kBins];
    const double scale = kBins / extent[axis];
    auto bin_of = [&](std::uint32_t prim) {
      const int b = static_cast<int>((centroids[prim][axis] - cbox.lo[axis]) * scale);
      return std::clamp(b, 0, kBins - 1);
    };
    for (std::uint32_t i = begin; i < end; ++i) {
      Bin& bin = bins[bin_of(order[i])];
      bin.b.extend(bounds[order[i]]);
      ++bin.count;
    }
    double cost[kBins - 1];
    Bounds left;
    std::uint32_t left_count = 0;
    for (int i = 0; i < kBins - 1; ++i) {
      left.extend(bins[i].b);
      left_count += bins[i].count;
      cost[i] = left_count * left.surface_area();
    }
    Bounds right;
    std::uint32_t right_count = 0;
    for (int i = kBins - 1; i > 0; --i) {
      right.extend(bins[i].b);
      right_count += bins[i].count;
      cost[i - 1] += right_count * right.surface_area();
    }
    int best = 0;
    for (int i = 1; i < kBins - 1; ++i) {
      if (cost[i] < cost[best]) best = i;
    }
    // Relative costs: traversal 1/8 of an intersection.
    const double split_cost = 0.125 + cost[best] / box.surface_area();
    if (n <= kMaxLeaf && split_cost >= n) return make_leaf();
    if (depth >= kMaxDepth) {
      if (n <= 0xffff) return make_leaf();
      return split_middle(index, begin, end, axis, depth);
    }
    auto mid_it = std::partition(order.begin() + begin, order.begin() + end,
                                 [&](std::uint32_t p) { return bin_of(p) <= best; });
    const std::uint32_t mid = static_cast<std::uint32_t>(mid_it - order.begin());
    if (mid == begin || mid == end) return split_middle(index, begin, end, axis, depth);
    return finish_interior(index, begin, mid, end, axis, depth);
  }

  std::uint32_t split_middle(std::uint32_t index, std::uint32_t begin, std::uint32_t end, int axis,
                             int depth) {
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                     [&](std::uint32_t a, std::uint32_t b) {
                       if (centroids[a][axis] != centroids[b][axis]) {
                         return centroids[a][axis] < centroids[b][axis];
                       }
                       return a < b;  // deterministic order for equal keys
                     });
    return finish_interior(index, begin, mid, end, axis, depth);
  }

  std::uint32_t finish_interior(std::uint32_t index, std::uint32_t begin, std::uint32_t mid,
                                std::uint32_t end, int, int depth) {
    build(begin, mid, depth + 1);  // first child: right after this node
    const std::uint32_t second = build(mid, end, depth + 1);
    nodes[index].offset = second;
    nodes[index].count = 0;
    return index;
  }
};

// Collapses a binary tree into a wide one: each wide node takes the children of its binary
// node and keeps opening the interior child with the largest surface area until it holds
// kWidth (the SAH's own measure of how likely a ray is to enter it).
struct Collapser {
  const std::vector<BVHNode>& binary;
  std::vector<WideNode>& wide;

  std::uint32_t collapse(std::uint32_t root) {
    const std::uint32_t index = static_cast<std::uint32_t>(wide.size());
    wide.emplace_back();
    constexpr int kWidth = WideNode::kWidth;
    std::uint32_t children[kWidth];
    int n = 0;
    if (binary[root].count > 0) {
      children[n++] = root;  // a tree that is a single leaf
    } else {
      children[n++] = root + 1;
      children[n++] = binary[root].offset;
    }
    while (n < kWidth) {
      int open = -1;
      double largest = -1;
      for (int i = 0; i < n; ++i) {
        const BVHNode& c = binary[children[i]];
        if (c.count == 0 && c.bounds.surface_area() > largest) {
          largest = c.bounds.surface_area();
          open = i;
        }
      }
      if (open < 0) break;
      const std::uint32_t c = children[open];
      children[open] = c + 1;
      children[n++] = binary[c].offset;
    }
    for (int i = 0; i < kWidth; ++i) {
      WideNode& w = wide[index];
      for (int a = 0; a < 3; ++a) {
        w.lo[a][i] = i < n ? round_down(binary[children[i]].bounds.lo[a]) : INFINITY;
        w.hi[a][i] = i < n ? round_up(binary[children[i]].bounds.hi[a]) : -INFINITY;
      }
    }
    wide[index].used = static_cast<std::uint8_t>((1u << n) - 1);
    for (int i = 0; i < n; ++i) {
      const BVHNode& c = binary[children[i]];
      if (c.count > 0) {
        wide[index].child[i] = c.offset;
        wide[index].count[i] = c.count;
      } else {
        const std::uint32_t child = collapse(children[i]);  // may move `wide`
        wide[index].child[i] = child;
      }
    }
    return index;
  }
};

}  // namespace

void BVH::build(const std::vector<Bounds>& bounds, std::vector<std::uint32_t>& order) {
  nodes_.clear();
  order.resize(bounds.size());
  std::iota(order.begin(), order.end(), 0u);
  if (bounds.empty()) return;
  std::vector<BVHNode> binary;
  Builder b{bounds, {}, order, binary};
  b.centroids.reserve(bounds.size());
  for (const Bounds& x : bounds) b.centroids.push_back(x.centroid());
  binary.reserve(2 * bounds.size());
  b.build(0, static_cast<std::uint32_t>(bounds.size()), 0);
  nodes_.reserve(binary.size() / (WideNode::kWidth - 1) + 1);
  Collapser{binary, nodes_}.collapse(0);
}

std::uint64_t BVH::bytes_for(std::uint64_t n) {
  // The build's centroids, order and binary tree (at most 2n nodes), the wide tree collapsed
  // from it, and the compact triangles and flags in leaf order.
  const std::uint64_t wide = 2 * n / (WideNode::kWidth - 1) + 1;
  return n * (sizeof(Vec3) + sizeof(std::uint32_t) + 2 * sizeof(BVHNode) +
              sizeof(TriangleVertices) + sizeof(std::uint8_t)) +
         wide * sizeof(WideNode);
}

void BVH::store_primitives(std::span<const Primitive> leaf_order) {
  triangles_.assign(leaf_order.size(), {});
  flags_.assign(leaf_order.size(), 0);
  for (std::size_t i = 0; i < leaf_order.size(); ++i) {
    const Primitive& p = leaf_order[i];
    flags_[i] = p.flags;
    if (p.type == ShapeType::Triangle || p.type == ShapeType::SmoothTriangle) {
      triangles_[i] = {p.a, p.b, p.c};
      flags_[i] |= kTriangleSlot;
    }
  }
}

namespace {

// The three lanes x, y, z of two double vectors (x, y) and (z, z) as floats, the fourth a copy
// of z; and a comparison's 64-bit lane masks packed the same way.
__m128 to_floats(__m128d xy, __m128d zz) {
  return _mm_movelh_ps(_mm_cvtpd_ps(xy), _mm_cvtpd_ps(zz));
}
__m128i packed(__m128d xy, __m128d zz) {
  return _mm_castps_si128(
      _mm_shuffle_ps(_mm_castpd_ps(xy), _mm_castpd_ps(zz), _MM_SHUFFLE(2, 0, 2, 0)));
}
__m128i select(__m128i mask, __m128i a, __m128i b) {  // mask ? a : b, lane by lane
  return _mm_or_si128(_mm_and_si128(mask, a), _mm_andnot_si128(mask, b));
}

}  // namespace

RayBoxTest::RayBoxTest(const Ray& ray) {
  // All three axes at once, with round_up's and round_down's arithmetic (bvh.h): the same
  // floats, without a branch or a loop.
  const __m128d o_xy = _mm_setr_pd(ray.o.x, ray.o.y), o_zz = _mm_set1_pd(ray.o.z);
  const __m128d d_xy = _mm_setr_pd(ray.d.x, ray.d.y), d_zz = _mm_set1_pd(ray.d.z);
  const __m128d one = _mm_set1_pd(1);
  const __m128 inverse = to_floats(_mm_div_pd(one, d_xy), _mm_div_pd(one, d_zz));
  inv[0] = _mm_shuffle_ps(inverse, inverse, _MM_SHUFFLE(0, 0, 0, 0));
  inv[1] = _mm_shuffle_ps(inverse, inverse, _MM_SHUFFLE(1, 1, 1, 1));
  inv[2] = _mm_shuffle_ps(inverse, inverse, _MM_SHUFFLE(2, 2, 2, 2));

  // The origin to the nearest floats f, and whether each came out below or above it (false
  // for NaN); one step of the bit pattern up (towards +inf) or down, ±0 to ±denorm_min.
  const __m128 f = to_floats(o_xy, o_zz);
  const __m128d f_xy = _mm_cvtps_pd(f), f_zz = _mm_cvtps_pd(_mm_movehl_ps(f, f));
  const __m128i below = packed(_mm_cmplt_pd(f_xy, o_xy), _mm_cmplt_pd(f_zz, o_zz));
  const __m128i above = packed(_mm_cmpgt_pd(f_xy, o_xy), _mm_cmpgt_pd(f_zz, o_zz));
  const __m128i bits = _mm_castps_si128(f);
  const __m128i zero = _mm_cmpeq_epi32(_mm_slli_epi32(bits, 1), _mm_setzero_si128());
  // +1 for a positive float, -1 for a negative one: 1 | (sign << 1).
  const __m128i step = _mm_or_si128(_mm_set1_epi32(1), _mm_slli_epi32(_mm_srai_epi32(bits, 31), 1));
  const __m128i up = select(zero, _mm_set1_epi32(1), _mm_add_epi32(bits, step));
  const __m128i down =
      select(zero, _mm_set1_epi32(static_cast<int>(0x80000001u)), _mm_sub_epi32(bits, step));
  const __m128i rounded_up = select(below, up, bits), rounded_down = select(above, down, bits);

  // The entry distance must not come out late nor the exit early: with a positive direction
  // the near plane is lo and the origin rounded up makes (lo - o) smaller. The direction's
  // signs are those of the inverse.
  const __m128i negative = _mm_srai_epi32(_mm_castps_si128(inverse), 31);
  const __m128 near = _mm_castsi128_ps(select(negative, rounded_down, rounded_up));
  const __m128 far = _mm_castsi128_ps(select(negative, rounded_up, rounded_down));
  near_origin[0] = _mm_shuffle_ps(near, near, _MM_SHUFFLE(0, 0, 0, 0));
  near_origin[1] = _mm_shuffle_ps(near, near, _MM_SHUFFLE(1, 1, 1, 1));
  near_origin[2] = _mm_shuffle_ps(near, near, _MM_SHUFFLE(2, 2, 2, 2));
  far_origin[0] = _mm_shuffle_ps(far, far, _MM_SHUFFLE(0, 0, 0, 0));
  far_origin[1] = _mm_shuffle_ps(far, far, _MM_SHUFFLE(1, 1, 1, 1));
  far_origin[2] = _mm_shuffle_ps(far, far, _MM_SHUFFLE(2, 2, 2, 2));
  const int signs = _mm_movemask_ps(_mm_castsi128_ps(negative));
  near_plane[0] = signs & 1;
  near_plane[1] = (signs >> 1) & 1;
  near_plane[2] = (signs >> 2) & 1;
}

}  // namespace dispatcher::builtin
