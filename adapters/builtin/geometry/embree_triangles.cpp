#include "adapters/builtin/geometry/embree_triangles.h"

#include "adapters/builtin/geometry/bvh.h"
#include "dispatcher/core/errors.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace dispatcher::builtin {

namespace {

// 1 - cos of the sharpest corner Embree gets (about 2.6 degrees): a corner of angle a grows
// into a spike of about 2 grow / a.
constexpr double kMinOneMinusCos = 1e-3;
// How far triangles grow, relative to the largest coordinate of the mesh: 2^7 times the
// rounding of a float coordinate (2^-23), so that nothing Embree's float rounding does to a
// ray (origin, direction, vertices, its edge and distance arithmetic: a few float steps of
// the mesh's coordinates) can put a triangle the double test hits outside its grown copy.
constexpr double kGrow = 0x1p-16;

// Counts of the filter's decisions from Embree's float hit alone, when checking is on.
std::atomic<bool> checking{false};
std::atomic<std::uint64_t> checked_fast{0}, checked_wrong{0};

// One query's exact ray and what it accepts; Embree hands the filter the context, which is
// the first member.
struct Query {
  RTCIntersectContext context;
  const Primitive* triangles;
  const EmbreeGroup* groups;
  Ray ray;
  double tmin, tmax;
  std::uint8_t skip, need;
  // Embree's distances (along its ray, from r.o + r.d s) at which a hit is certainly within
  // (tmin, tmax): `behind` inside either end, far more than Embree's rounding of them.
  float sure_from = 0, sure_to = 0;
  bool exact = false;  // decide every candidate with the double test (the fallback)
};

// The engine's own answer for triangle p: its distance, or kInfinity (not hit in
// (tmin, tmax)).
double decide(const Primitive& p, const Query& q) {
  return intersect_triangle(p.a, p.b, p.c, q.ray.o, q.ray.d, q.tmin, q.tmax);
}

// Whether Embree's float hit on the grown copy (distance t, barycentrics u, v, unnormalised
// normal n) decides on its own that the double test hits: the point lies `grow` inside the
// triangle and `behind` inside (tmin, tmax). Both margins are hundreds of float steps of the
// mesh's coordinates; Embree's errors in the point grow as 1 / cos of the angle between the
// ray and the normal, so the ray must meet the surface within about 83 degrees of its normal
// (cos >= 1/8).
bool surely_hit(const Query& q, const EmbreeGroup& g, float t, float u, float v, Vec3 n) {
  if (!(t >= q.sure_from && t <= q.sure_to)) return false;
  if (!(u >= g.inside && v >= g.inside && 1 - u - v >= g.inside)) return false;
  const double c = dot(n, q.ray.d);
  return 64 * c * c >= dot(n, n) * dot(q.ray.d, q.ray.d);
}

// With checking on: counts a decision taken without the double test (`hit`: whether it kept
// the candidate), and counts it wrong when the double test says otherwise.
void check(const Primitive& p, const Query& q, bool hit) {
  if (!checking.load(std::memory_order_relaxed)) return;
  ++checked_fast;
  if ((decide(p, q) != kInfinity) != hit) ++checked_wrong;
}

// Embree proposes a candidate only nearer than the one it keeps, so the last one kept is
// the hit it returns.
void filter(const RTCFilterFunctionNArguments* args) {
  Query& q = *reinterpret_cast<Query*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    const EmbreeGroup& g = q.groups[RTCHitN_geomID(args->hit, args->N, i)];
    if ((g.flags & q.skip) || (g.flags & q.need) != q.need) {
      args->valid[i] = 0;
      continue;
    }
    const Primitive& p = q.triangles[g.first + RTCHitN_primID(args->hit, args->N, i)];
    if (&p == q.ray.leaving) {  // the triangle the ray leaves, away from its plane
      args->valid[i] = 0;
      check(p, q, false);
      continue;
    }
    const Vec3 n(RTCHitN_Ng_x(args->hit, args->N, i), RTCHitN_Ng_y(args->hit, args->N, i),
                 RTCHitN_Ng_z(args->hit, args->N, i));
    if (!q.exact &&
        surely_hit(q, g, RTCRayN_tfar(args->ray, args->N, i), RTCHitN_u(args->hit, args->N, i),
                   RTCHitN_v(args->hit, args->N, i), n)) {
      check(p, q, true);  // kept without reading the triangle
      continue;
    }
    if (decide(p, q) == kInfinity) args->valid[i] = 0;
  }
}

// The process's Embree device (its thread pool serves every world); null if Embree cannot
// trace with filters here.
RTCDevice shared_device() {
  static const RTCDevice device = [] {
    RTCDevice d = rtcNewDevice(nullptr);
    if (d && (!rtcGetDeviceProperty(d, RTC_DEVICE_PROPERTY_FILTER_FUNCTION_SUPPORTED) ||
              !rtcGetDeviceProperty(d, RTC_DEVICE_PROPERTY_TRIANGLE_GEOMETRY_SUPPORTED))) {
      rtcReleaseDevice(d);
      d = nullptr;
    }
    return d;
  }();
  return device;
}

// The corners of p, each moved in p's plane so that every edge lies `grow` further out
// (a copy of p scaled about its incentre).
void grown(const Primitive& p, double grow, Vec3 out[3]) {
  const Vec3 v[3] = {p.a, p.b, p.c};
  const Vec3 n = cross(v[1] - v[0], v[2] - v[0]);
  Vec3 side[3];  // side[i]: the outward unit normal, in the plane, of the edge v[i] v[i+1]
  for (int i = 0; i < 3; ++i) {
    const Vec3 m = normalize(cross(v[(i + 1) % 3] - v[i], n));
    side[i] = dot(m, v[(i + 2) % 3] - v[i]) > 0 ? -m : m;
  }
  for (int i = 0; i < 3; ++i) {
    const Vec3 a = side[(i + 2) % 3], b = side[i];  // the edges that meet at v[i]
    out[i] = v[i] + (a + b) * (grow / (1 + dot(a, b)));
  }
}

// The filter's group of triangle p: its flags, and k with its grown copy's smallest height
// at least 2^k grow (-1 when that is under 8 grow: too thin for a barycentric margin).
int group_key(const Primitive& p, double grow) {
  Vec3 g[3];
  grown(p, grow, g);
  const double longest = std::max({length(g[1] - g[0]), length(g[2] - g[1]), length(g[0] - g[2])});
  const double height = length(cross(g[1] - g[0], g[2] - g[0])) / longest;
  const int k = std::min(40, static_cast<int>(std::floor(std::log2(height / grow))));
  return p.flags << 8 | (k < 3 ? 0 : k + 1);
}

}  // namespace

struct EmbreeTriangles::Window {
  double s;                  // Embree's ray starts at r.o + r.d s
  double tnear, tfar;        // and covers (s + tnear, s + tfar)
  float sure_from, sure_to;  // Query's
};

bool EmbreeTriangles::available() { return shared_device() != nullptr; }

bool EmbreeTriangles::takes(const Primitive& p, double largest) {
  const Vec3 v[3] = {p.a, p.b, p.c};
  const double shortest = 0x1p-13 * largest;  // 2^10 float steps (2^-23 each)
  for (int i = 0; i < 3; ++i) {
    const Vec3 e1 = v[(i + 1) % 3] - v[i], e2 = v[(i + 2) % 3] - v[i];
    const double l1 = length(e1), l2 = length(e2);
    if (!(l1 >= shortest && l2 >= shortest) || 1 - dot(e1, e2) / (l1 * l2) < kMinOneMinusCos) {
      return false;
    }
  }
  return true;
}

EmbreeTriangles::~EmbreeTriangles() {
  if (scene_) rtcReleaseScene(static_cast<RTCScene>(scene_));
}

void EmbreeTriangles::build(Primitive* triangles, std::size_t count, double largest) {
  RTCDevice device = shared_device();
  if (!device || count == 0) return;
  if (count > std::numeric_limits<unsigned>::max() / 3) {
    throw Error("the built-in engine: " + std::to_string(count) +
                " triangles are more than one Embree mesh holds");
  }
  triangles_ = triangles;
  grow_ = kGrow * largest;

  // One Embree geometry per group, the triangles sorted by it.
  std::vector<std::pair<int, std::uint32_t>> keys(count);
  for (std::size_t i = 0; i < count; ++i) {
    keys[i] = {group_key(triangles[i], grow_), static_cast<std::uint32_t>(i)};
  }
  std::sort(keys.begin(), keys.end());
  {
    std::vector<Primitive> sorted;
    sorted.reserve(count);
    for (const auto& k : keys) sorted.push_back(triangles[k.second]);
    std::copy(sorted.begin(), sorted.end(), triangles);
  }

  RTCScene scene = rtcNewScene(device);
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  bool buffers = true;
  for (std::size_t first = 0; first < count && buffers;) {
    std::size_t end = first;
    while (end < count && keys[end].first == keys[first].first) ++end;
    const std::size_t n = end - first;
    const int k = (keys[first].first & 0xff) - 1;
    groups_.push_back({first, static_cast<std::uint8_t>(keys[first].first >> 8),
                       k < 0 ? 2.0f : std::ldexp(1.0f, 1 - k)});
    RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 3 * n));
    auto* index = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), n));
    buffers = v && index;
    for (std::size_t i = 0; buffers && i < n; ++i) {
      Vec3 corners[3];
      grown(triangles[first + i], grow_, corners);
      for (int c = 0; c < 3; ++c) {
        box_.extend(corners[c]);
        float* out = v + 9 * i + 3 * c;
        out[0] = static_cast<float>(corners[c].x);
        out[1] = static_cast<float>(corners[c].y);
        out[2] = static_cast<float>(corners[c].z);
        index[3 * i + c] = static_cast<unsigned>(3 * i + c);
      }
    }
    if (buffers) {
      rtcSetGeometryIntersectFilterFunction(geometry, filter);
      rtcSetGeometryOccludedFilterFunction(geometry, filter);
      rtcCommitGeometry(geometry);
      rtcAttachGeometryByID(scene, geometry, static_cast<unsigned>(groups_.size() - 1));
    }
    rtcReleaseGeometry(geometry);
    first = end;
  }
  box_.lo = box_.lo - Vec3(grow_);  // and the float rounding of the corners
  box_.hi = box_.hi + Vec3(grow_);
  rtcCommitScene(scene);
  if (const RTCError e = rtcGetDeviceError(device); e != RTC_ERROR_NONE || !buffers) {
    rtcReleaseScene(scene);
    groups_.clear();
    throw Error("the built-in engine: Embree could not build its tree over " +
                std::to_string(count) + " triangles (error " + std::to_string(int(e)) +
                (e == RTC_ERROR_OUT_OF_MEMORY ? ": out of memory)" : ")"));
  }
  scene_ = scene;
}

void EmbreeTriangles::check_fast_decisions(bool on) {
  checked_fast = 0;
  checked_wrong = 0;
  checking = on;
}

EmbreeTriangles::FastChecks EmbreeTriangles::fast_checks() {
  return {checked_fast.load(), checked_wrong.load()};
}

bool EmbreeTriangles::window(const Ray& r, double tmin, double tmax, Window& w) const {
  double t0 = tmin, t1 = tmax;
  // From inside the box (camera and spawned rays in a mesh's scene) the ray starts at tmin.
  const bool inside = r.o.x >= box_.lo.x && r.o.x <= box_.hi.x && r.o.y >= box_.lo.y &&
                      r.o.y <= box_.hi.y && r.o.z >= box_.lo.z && r.o.z <= box_.hi.z;
  for (int a = 0; a < 3 && !inside; ++a) {
    if (r.d[a] == 0) {
      if (r.o[a] < box_.lo[a] || r.o[a] > box_.hi[a]) return false;
      continue;
    }
    const double inv = 1 / r.d[a];
    double tn = (box_.lo[a] - r.o[a]) * inv, tf = (box_.hi[a] - r.o[a]) * inv;
    if (tn > tf) std::swap(tn, tf);
    t0 = std::max(t0, tn);
    t1 = std::min(t1, tf);
  }
  // Starting and ending `behind` out covers Embree's rounding of distances (and that of this
  // slab test, far smaller); the filter decides what is in (tmin, tmax).
  const double behind = 4 * grow_ / max_abs(r.d);
  if (!(t0 <= t1 + behind)) return false;
  w.s = t0 - behind;
  w.tnear = std::max(0.0, tmin - behind - w.s);
  w.tfar = t1 + behind - w.s;
  w.sure_from = round_up(tmin + behind - w.s);
  w.sure_to =
      tmax == kInfinity ? std::numeric_limits<float>::infinity() : round_down(tmax - behind - w.s);
  return true;
}

namespace {

RTCRay embree_ray(const Ray& r, double s, double tnear, double tfar) {
  RTCRay e{};
  const Vec3 o = r.o + r.d * s;
  e.org_x = static_cast<float>(o.x);
  e.org_y = static_cast<float>(o.y);
  e.org_z = static_cast<float>(o.z);
  e.dir_x = static_cast<float>(r.d.x);
  e.dir_y = static_cast<float>(r.d.y);
  e.dir_z = static_cast<float>(r.d.z);
  e.tnear = round_down(tnear);
  e.tfar = tfar == kInfinity ? std::numeric_limits<float>::infinity() : round_up(tfar);
  e.mask = ~0u;
  return e;
}

}  // namespace

std::int64_t EmbreeTriangles::nearest(const Ray& r, double tmin, double& tmax, std::uint8_t skip,
                                      std::uint8_t need, TriangleCrossing& crossing) const {
  Window w;
  if (!window(r, tmin, tmax, w)) return -1;
  Query q{{}, triangles_, groups_.data(), r, tmin, tmax, skip, need, w.sure_from, w.sure_to};
  for (;;) {
    rtcInitIntersectContext(&q.context);
    RTCRayHit rh{};
    rh.ray = embree_ray(r, w.s, w.tnear, w.tfar);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(static_cast<RTCScene>(scene_), &q.context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return -1;
    const std::size_t i = groups_[rh.hit.geomID].first + rh.hit.primID;
    // The double test of the hit Embree returns, once more for its crossing (the triangle is
    // in the cache now): the hit record is made from it.
    const Primitive& p = triangles_[i];
    if (cross_triangle(p.a, p.b, p.c, r.o, r.d, crossing) &&
        triangle_hit_in(crossing, tmin, tmax)) {
      tmax = crossing.t;
      return static_cast<std::int64_t>(i);
    }
    // Embree's float hit misled the filter (its margins make that not expected): again, with
    // the double test deciding every candidate.
    if (q.exact) return -1;
    q.exact = true;
  }
}

bool EmbreeTriangles::any(const Ray& r, double tmin, double tmax, std::uint8_t skip,
                          std::uint8_t need) const {
  Window w;
  if (!window(r, tmin, tmax, w)) return false;
  Query q{{}, triangles_, groups_.data(), r, tmin, tmax, skip, need, w.sure_from, w.sure_to};
  rtcInitIntersectContext(&q.context);
  RTCRay ray = embree_ray(r, w.s, w.tnear, w.tfar);
  rtcOccluded1(static_cast<RTCScene>(scene_), &q.context, &ray);
  return ray.tfar == -std::numeric_limits<float>::infinity();
}

}  // namespace dispatcher::builtin
