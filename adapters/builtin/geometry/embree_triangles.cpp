#include "adapters/builtin/geometry/embree_triangles.h"

#include "adapters/builtin/geometry/bvh.h"
#include "dispatcher/core/errors.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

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

// One query's exact ray and what it accepts; Embree hands the filter the context, which is
// the first member.
struct Query {
  RTCIntersectContext context;
  const Primitive* triangles;
  Ray ray;
  double tmin, tmax;
  std::uint8_t skip, need;
  double accepted = kInfinity;  // the distance of the last candidate the filter kept
};

// The engine's own answer for triangle p: its distance, or kInfinity (not hit in
// (tmin, tmax), or a triangle the query passes over).
double decide(const Primitive& p, const Query& q) {
  if ((p.flags & q.skip) || (p.flags & q.need) != q.need) return kInfinity;
  return intersect_triangle(p.a, p.b, p.c, q.ray.o, q.ray.d, q.tmin, q.tmax);
}

// Embree proposes a candidate only nearer than the one it keeps, so the last one kept is
// the hit it returns.
void filter(const RTCFilterFunctionNArguments* args) {
  Query& q = *reinterpret_cast<Query*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    const double t = decide(q.triangles[RTCHitN_primID(args->hit, args->N, i)], q);
    if (t == kInfinity) {
      args->valid[i] = 0;
    } else {
      q.accepted = t;
    }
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

// The corners of p, each moved in p's plane so that every edge lies `grow` further out.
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

}  // namespace

struct EmbreeTriangles::Window {
  double s;            // Embree's ray starts at r.o + r.d s
  double tnear, tfar;  // and covers (s + tnear, s + tfar)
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

void EmbreeTriangles::build(const Primitive* triangles, std::size_t count, double largest) {
  RTCDevice device = shared_device();
  if (!device || count == 0) return;
  if (count > std::numeric_limits<unsigned>::max() / 3) {
    throw Error("the built-in engine: " + std::to_string(count) +
                " triangles are more than one Embree mesh holds");
  }
  triangles_ = triangles;
  grow_ = kGrow * largest;

  RTCScene scene = rtcNewScene(device);
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 3 * count));
  auto* index = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), count));
  if (v && index) {
    for (std::size_t i = 0; i < count; ++i) {
      Vec3 corners[3];
      grown(triangles[i], grow_, corners);
      for (int k = 0; k < 3; ++k) {
        box_.extend(corners[k]);
        float* out = v + 9 * i + 3 * k;
        out[0] = static_cast<float>(corners[k].x);
        out[1] = static_cast<float>(corners[k].y);
        out[2] = static_cast<float>(corners[k].z);
        index[3 * i + k] = static_cast<unsigned>(3 * i + k);
      }
    }
    box_.lo = box_.lo - Vec3(grow_);  // and the float rounding of the corners
    box_.hi = box_.hi + Vec3(grow_);
    rtcSetGeometryIntersectFilterFunction(geometry, filter);
    rtcSetGeometryOccludedFilterFunction(geometry, filter);
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene, geometry);
  }
  rtcReleaseGeometry(geometry);
  rtcCommitScene(scene);
  if (const RTCError e = rtcGetDeviceError(device); e != RTC_ERROR_NONE || !v || !index) {
    rtcReleaseScene(scene);
    throw Error("the built-in engine: Embree could not build its tree over " +
                std::to_string(count) + " triangles (error " + std::to_string(int(e)) +
                (e == RTC_ERROR_OUT_OF_MEMORY ? ": out of memory)" : ")"));
  }
  scene_ = scene;
}

bool EmbreeTriangles::window(const Ray& r, double tmin, double tmax, Window& w) const {
  double t0 = tmin, t1 = tmax;
  for (int a = 0; a < 3; ++a) {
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
                                      std::uint8_t need) const {
  Window w;
  if (!window(r, tmin, tmax, w)) return -1;
  Query q{{}, triangles_, r, tmin, tmax, skip, need};
  rtcInitIntersectContext(&q.context);
  RTCRayHit rh{};
  rh.ray = embree_ray(r, w.s, w.tnear, w.tfar);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(static_cast<RTCScene>(scene_), &q.context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return -1;
  tmax = q.accepted;
  return rh.hit.primID;
}

bool EmbreeTriangles::any(const Ray& r, double tmin, double tmax, std::uint8_t skip,
                          std::uint8_t need) const {
  Window w;
  if (!window(r, tmin, tmax, w)) return false;
  Query q{{}, triangles_, r, tmin, tmax, skip, need};
  rtcInitIntersectContext(&q.context);
  RTCRay ray = embree_ray(r, w.s, w.tnear, w.tfar);
  rtcOccluded1(static_cast<RTCScene>(scene_), &q.context, &ray);
  return ray.tfar == -std::numeric_limits<float>::infinity();
}

}  // namespace dispatcher::builtin
