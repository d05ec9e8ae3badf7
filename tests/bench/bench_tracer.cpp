// Tracing speed of the built-in engine against Embree's on the same triangles and the same
// rays: camera rays (coherent), shadow rays to a point light (any hit) and cosine-distributed
// diffuse rays from the camera hits (incoherent), one thread and all cores. Prints Mrays/s,
// the ratio ours/Embree, build times and how often the two agree on hit, miss and distance;
// and the engine's own BVH on one thread (what it traces meshes with when Embree does not).
//   bench_tracer [--cells N] [--width W] [--height H] [--repeat R]
#include "adapters/builtin/render/sampling.h"
#include "adapters/builtin/render/world.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

using namespace dispatcher::builtin;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// A terrain of cells x cells quads (two triangles each) with shared vertices: ridges and
// valleys at several scales, seen at a grazing angle, so rays pass many overlapping boxes.
std::shared_ptr<MeshData> make_terrain(int cells) {
  auto mesh = std::make_shared<MeshData>();
  const int n = cells + 1;
  mesh->vertices.reserve(static_cast<std::size_t>(n) * n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = 20.0 * i / cells - 10, z = 20.0 * j / cells - 10;
      double h = 0, amplitude = 1.5, frequency = 0.35;
      for (int octave = 0; octave < 5; ++octave) {
        h += amplitude * std::sin(frequency * x + 1.7 * octave) *
             std::cos(frequency * 1.3 * z - 0.6 * octave);
        amplitude *= 0.5;
        frequency *= 2.1;
      }
      mesh->vertices.emplace_back(x, std::abs(h) * 1.2 - 0.8, z);
    }
  }
  mesh->triangles.reserve(2 * static_cast<std::size_t>(cells) * cells);
  for (int j = 0; j < cells; ++j) {
    for (int i = 0; i < cells; ++i) {
      const int v00 = j * n + i, v10 = v00 + 1, v01 = v00 + n, v11 = v01 + 1;
      MeshData::Triangle a, b;
      a.v[0] = v00;
      a.v[1] = v01;
      a.v[2] = v10;
      b.v[0] = v10;
      b.v[1] = v01;
      b.v[2] = v11;
      mesh->triangles.push_back(a);
      mesh->triangles.push_back(b);
    }
  }
  return mesh;
}

RTCRayHit embree_ray(const Ray& r, double tmax) {
  RTCRayHit rh{};
  rh.ray.org_x = static_cast<float>(r.o.x);
  rh.ray.org_y = static_cast<float>(r.o.y);
  rh.ray.org_z = static_cast<float>(r.o.z);
  rh.ray.dir_x = static_cast<float>(r.d.x);
  rh.ray.dir_y = static_cast<float>(r.d.y);
  rh.ray.dir_z = static_cast<float>(r.d.z);
  // Embree traces in float: an origin rounded to float may lie a float step inside the surface
  // it leaves, so the ray starts a few float steps out (what Embree's users do), else it
  // would hit its own surface and stop early, which would flatter Embree's rates.
  rh.ray.tnear = 64 * std::numeric_limits<float>::epsilon() * static_cast<float>(1 + max_abs(r.o));
  rh.ray.tfar =
      tmax == kInfinity ? std::numeric_limits<float>::infinity() : static_cast<float>(tmax);
  rh.ray.mask = 0xffffffffu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

// Where the hit record's numbers go, so that its reads are not optimised away: one per thread,
// since a shared one would make the threads wait for each other's writes.
thread_local volatile double record_sink = 0;

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// Runs body(i) for i in [0, count) on `threads` threads (interleaved blocks of 256). Returns
// seconds: one thread's CPU time (robust against other work on a shared machine), or the
// wall time with several threads (what scaling is about).
double run(int threads, std::size_t count, const std::function<bool(std::size_t)>& body) {
  std::atomic<std::size_t> next{0}, hits{0};
  auto work = [&] {
    std::size_t mine = 0;  // counted, so that no call can be optimised away
    for (;;) {
      const std::size_t begin = next.fetch_add(256);
      if (begin >= count) break;
      const std::size_t end = std::min(count, begin + 256);
      for (std::size_t i = begin; i < end; ++i) mine += body(i);
    }
    hits += mine;
  };
  if (threads == 1) {
    const double t0 = thread_cpu_seconds();
    work();
    return thread_cpu_seconds() - t0;
  }
  const double t0 = now();
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  return now() - t0;
}

struct Options {
  int cells = 710;  // 2 * 710^2 = 1,008,200 triangles
  int width = 640, height = 480;
  int repeat = 3;
};

Options parse_options(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string key = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "bench_tracer: %s needs a value\n", key.c_str());
      std::exit(2);
    }
    char* end = nullptr;
    const long v = std::strtol(argv[++i], &end, 10);
    if (*end != '\0' || v <= 0 || v > 100000) {
      std::fprintf(stderr, "bench_tracer: %s: '%s' is not a positive integer up to 100000\n",
                   key.c_str(), argv[i]);
      std::exit(2);
    }
    if (key == "--cells")
      o.cells = static_cast<int>(v);
    else if (key == "--width")
      o.width = static_cast<int>(v);
    else if (key == "--height")
      o.height = static_cast<int>(v);
    else if (key == "--repeat")
      o.repeat = static_cast<int>(v);
    else {
      std::fprintf(stderr,
                   "bench_tracer: unknown option %s (--cells, --width, --height, --repeat)\n",
                   key.c_str());
      std::exit(2);
    }
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse_options(argc, argv);
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));

  const std::shared_ptr<MeshData> mesh = make_terrain(opt.cells);
  std::printf("mesh: %zu triangles, %zu shared vertices; %dx%d camera rays; %d cores\n",
              mesh->triangles.size(), mesh->vertices.size(), opt.width, opt.height, cores);

  // Ours: the engine's World over a scene holding the mesh, as the parser would make it.
  Scene scene;
  ObjectNode node;
  node.kind = ObjectNode::Kind::Mesh;
  node.mesh = mesh;
  scene.objects.push_back(node);
  double t0 = now();
  const World world(scene, opt.width, opt.height);
  const double our_build = now() - t0;

  // Embree: the same vertices (in float) and indices, default build quality.
  RTCDevice device = rtcNewDevice(nullptr);
  if (!device) {
    std::fprintf(stderr, "bench_tracer: Embree: rtcNewDevice failed (error %d)\n",
                 rtcGetDeviceError(nullptr));
    return 1;
  }
  // The same vertices (in float) and indices in a scene of Embree's, default build quality;
  // `flags` RTC_SCENE_FLAG_ROBUST for its watertight mode (what the engine's tracing uses).
  float* vertices = nullptr;
  unsigned* indices = nullptr;
  auto embree_scene = [&](RTCSceneFlags flags) {
    RTCScene scene = rtcNewScene(device);
    rtcSetSceneFlags(scene, flags);
    RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                           RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                           mesh->vertices.size()));
    for (std::size_t i = 0; i < mesh->vertices.size(); ++i) {
      vertices[3 * i] = static_cast<float>(mesh->vertices[i].x);
      vertices[3 * i + 1] = static_cast<float>(mesh->vertices[i].y);
      vertices[3 * i + 2] = static_cast<float>(mesh->vertices[i].z);
    }
    indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0,
                                                             RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                             mesh->triangles.size()));
    for (std::size_t i = 0; i < mesh->triangles.size(); ++i) {
      for (int k = 0; k < 3; ++k)
        indices[3 * i + k] = static_cast<unsigned>(mesh->triangles[i].v[k]);
    }
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
    rtcCommitScene(scene);
    return scene;
  };
  // The robust scene first: the hit record reads the buffers of the last one made, which hold
  // the same numbers.
  RTCScene robust = embree_scene(RTC_SCENE_FLAG_ROBUST);
  t0 = now();
  RTCScene escene = embree_scene(RTC_SCENE_FLAG_NONE);
  const double embree_build = now() - t0;

  t0 = now();
  const World own(scene, opt.width, opt.height, MeshTracing::OwnBvh);
  const double own_build = now() - t0;
  std::printf(
      "build: ours %.2fs (World: triangles, Embree's tree over them%s), Embree %.2fs (%d "
      "threads), our own BVH %.2fs (1 thread)\n",
      our_build, world.embree_traces_triangles() ? "" : " NOT USED", embree_build, cores,
      own_build);

  // Camera rays: a pinhole above one corner of the terrain, looking across it.
  const Vec3 eye(-11, 3.5, -11), target(2, -0.5, 2);
  const Vec3 forward = normalize(target - eye);
  const Vec3 right = normalize(cross(Vec3(0, 1, 0), forward));
  const Vec3 up = cross(forward, right);
  const double aspect = static_cast<double>(opt.width) / opt.height, half = std::tan(0.5 * 0.9);
  std::vector<Ray> camera_rays;
  camera_rays.reserve(static_cast<std::size_t>(opt.width) * opt.height);
  for (int y = 0; y < opt.height; ++y) {
    for (int x = 0; x < opt.width; ++x) {
      const double u = (2 * (x + 0.5) / opt.width - 1) * half * aspect;
      const double v = (1 - 2 * (y + 0.5) / opt.height) * half;
      camera_rays.push_back({eye, normalize(forward + right * u + up * v)});
    }
  }
  // Our camera hits are the start points of the shadow and diffuse rays of both tracers.
  std::vector<Hit> camera_hits(camera_rays.size());
  std::vector<char> camera_hit(camera_rays.size());
  for (std::size_t i = 0; i < camera_rays.size(); ++i) {
    camera_hit[i] = world.intersect(camera_rays[i], kInfinity, camera_hits[i]);
  }
  const Vec3 light(-30, 14, 8);
  struct ShadowRay {
    Vec3 from, to;
    const Primitive* leaving;  // the triangle it starts on, which it need not test
  };
  std::vector<ShadowRay> shadow_rays;
  std::vector<Ray> diffuse_rays;
  for (std::size_t i = 0; i < camera_rays.size(); ++i) {
    if (!camera_hit[i]) continue;
    const Hit& h = camera_hits[i];
    const Vec3 n = dot(h.normal, camera_rays[i].d) < 0 ? h.normal : -h.normal;  // facing the eye
    const Vec3 from = spawn_origin(h, light - h.point);
    shadow_rays.push_back({from, light, left_behind(h, light - h.point, light - from)});
    const std::uint32_t x = static_cast<std::uint32_t>(i % opt.width),
                        y = static_cast<std::uint32_t>(i / opt.width);
    const Vec3 w =
        sample_cosine_hemisphere(n, sample_uniform(x, y, 0, 0, 7), sample_uniform(x, y, 0, 1, 7));
    diffuse_rays.push_back(spawn_ray(h, w, w));
  }

  RTCIntersectContext context;
  rtcInitIntersectContext(&context);

  std::printf("\n%-8s %8s %8s | %14s %14s %6s | %14s %14s %6s | %7s | %14s %6s | %14s %6s\n",
              "rays", "count", "agree", "ours 1 thread", "Embree 1 thr", "ratio", "ours all",
              "Embree all", "ratio", "scaling", "own BVH 1 thr", "ratio", "Embree+hit 1 t",
              "ratio");
  using Body = std::function<bool(std::size_t)>;
  // Each row's rates against Embree's watertight mode, printed as a second table.
  struct RobustRow {
    const char* name;
    double ours[2], robust[2], robust_hit[2];  // [1 thread, all cores]; robust_hit 0: none
  };
  std::vector<RobustRow> robust_rows;
  auto report = [&](const char* name, std::size_t count, double agree, const Body& ours,
                    const Body& embree, const Body& own_bvh, const Body* embree_hit,
                    const Body& robust_any, const Body* robust_hit) {
    // [ours, Embree, our own BVH, Embree with a hit record, Embree robust, Embree robust with
    // a hit record][1 thread, all cores]: the best of `repeat` runs, taken in turns so that
    // all see the same load from elsewhere (our own BVH and Embree with a hit record on one
    // thread only).
    double rate[6][2] = {};
    const Body* bodies[6] = {&ours, &embree, &own_bvh, embree_hit, &robust_any, robust_hit};
    for (int r = 0; r < opt.repeat; ++r) {
      for (int c = 0; c < 2; ++c) {
        for (int who = 0; who < 6; ++who) {
          if (bodies[who] == nullptr || (c == 1 && (who == 2 || who == 3))) continue;
          const double s = run(c == 0 ? 1 : cores, count, *bodies[who]);
          rate[who][c] = std::max(rate[who][c], count / s * 1e-6);
        }
      }
    }
    std::printf(
        "%-8s %8zu %7.3f%% | %9.2f Mr/s %9.2f Mr/s %5.2fx | %9.2f Mr/s %9.2f Mr/s %5.2fx | %6.2fx "
        "| %9.2f Mr/s %5.2fx | ",
        name, count, 100 * agree, rate[0][0], rate[1][0], rate[0][0] / rate[1][0], rate[0][1],
        rate[1][1], rate[0][1] / rate[1][1], rate[0][1] / rate[0][0], rate[2][0],
        rate[2][0] / rate[1][0]);
    if (embree_hit) {
      std::printf("%9.2f Mr/s %5.2fx\n", rate[3][0], rate[0][0] / rate[3][0]);
    } else {
      std::printf("%14s %6s\n", "(no record)", "");
    }
    robust_rows.push_back(
        {name, {rate[0][0], rate[0][1]}, {rate[4][0], rate[4][1]}, {rate[5][0], rate[5][1]}});
  };
  // Ours against Embree in its watertight mode (RTC_SCENE_FLAG_ROBUST, the mode the engine's
  // tracing runs Embree in), without and with the hit record of the last table's column.
  auto report_robust = [&] {
    std::printf("\nagainst Embree's watertight mode (RTC_SCENE_FLAG_ROBUST):\n");
    std::printf("%-8s | %14s %14s %6s | %14s %6s | %14s %14s %6s | %14s %6s\n", "rays",
                "ours 1 thread", "robust 1 thr", "ratio", "robust+hit 1 t", "ratio", "ours all",
                "robust all", "ratio", "robust+hit all", "ratio");
    for (const RobustRow& row : robust_rows) {
      std::printf("%-8s |", row.name);
      for (int c = 0; c < 2; ++c) {
        std::printf(" %9.2f Mr/s %9.2f Mr/s %5.2fx |", row.ours[c], row.robust[c],
                    row.ours[c] / row.robust[c]);
        if (row.robust_hit[c] > 0) {
          std::printf(" %9.2f Mr/s %5.2fx%s", row.robust_hit[c], row.ours[c] / row.robust_hit[c],
                      c == 0 ? " |" : "\n");
        } else {
          std::printf(" %14s %6s%s", "(no record)", "", c == 0 ? " |" : "\n");
        }
      }
    }
  };

  // What a renderer reads after rtcIntersect1 for its hit record (as Cycles does): the hit
  // triangle's indices and vertices, for the point and the unit geometric normal.
  auto embree_hit_record = [&](const RTCRayHit& rh) {
    const unsigned* t = indices + 3 * rh.hit.primID;
    const Vec3 v0(vertices[3 * t[0]], vertices[3 * t[0] + 1], vertices[3 * t[0] + 2]);
    const Vec3 v1(vertices[3 * t[1]], vertices[3 * t[1] + 1], vertices[3 * t[1] + 2]);
    const Vec3 v2(vertices[3 * t[2]], vertices[3 * t[2] + 1], vertices[3 * t[2] + 2]);
    const double u = rh.hit.u, v = rh.hit.v;
    const Vec3 p = v0 * (1 - u - v) + v1 * u + v2 * v;
    const Vec3 n = normalize(cross(v1 - v0, v2 - v0));
    record_sink = record_sink + p.x + n.y;
  };

  // Nearest-hit rays: agreement on hit or miss, and on the distance to 1e-4 relative.
  auto nearest = [&](const char* name, const std::vector<Ray>& rays) {
    std::vector<double> ours_t(rays.size()), embree_t(rays.size());
    std::size_t agree = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
      Hit h;
      ours_t[i] = world.intersect(rays[i], kInfinity, h) ? h.t : kInfinity;
      RTCRayHit rh = embree_ray(rays[i], kInfinity);
      rtcIntersect1(escene, &context, &rh);
      embree_t[i] = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID ? rh.ray.tfar : kInfinity;
      if (ours_t[i] == kInfinity || embree_t[i] == kInfinity) {
        agree += ours_t[i] == embree_t[i];
      } else {
        agree += std::abs(ours_t[i] - embree_t[i]) <= 1e-4 * std::max(1.0, ours_t[i]);
      }
    }
    auto embree_nearest = [&](RTCScene scene, bool record) -> Body {
      return [&, scene, record](std::size_t i) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRayHit rh = embree_ray(rays[i], kInfinity);
        rtcIntersect1(scene, &ctx, &rh);
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
        if (record) embree_hit_record(rh);
        return true;
      };
    };
    const Body embree_with_record = embree_nearest(escene, true);
    const Body robust_with_record = embree_nearest(robust, true);
    report(
        name, rays.size(), static_cast<double>(agree) / rays.size(),
        [&](std::size_t i) {
          Hit h;
          return world.intersect(rays[i], kInfinity, h);
        },
        embree_nearest(escene, false),
        [&](std::size_t i) {
          Hit h;
          return own.intersect(rays[i], kInfinity, h);
        },
        &embree_with_record, embree_nearest(robust, false), &robust_with_record);
  };

  nearest("camera", camera_rays);

  // Shadow rays: World::visibility (any hit up to the light) against rtcOccluded1.
  auto embree_shadow = [&](RTCScene scene, const ShadowRay& s, RTCIntersectContext& ctx) {
    const Vec3 d = s.to - s.from;
    const double dist = length(d);
    RTCRayHit rh = embree_ray({s.from, d / dist}, dist);
    rtcOccluded1(scene, &ctx, &rh.ray);
    return rh.ray.tfar < 0;  // Embree sets tfar to -inf on an occluded ray
  };
  auto embree_occluded = [&](RTCScene scene) -> Body {
    return [&, scene](std::size_t i) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      return embree_shadow(scene, shadow_rays[i], ctx);
    };
  };
  std::size_t shadow_agree = 0, blocked = 0;
  for (const ShadowRay& s : shadow_rays) {
    const bool ours = world.visibility(s.from, s.to, false, s.leaving).is_black();
    shadow_agree += ours == embree_shadow(escene, s, context);
    blocked += ours;
  }
  report(
      "shadow", shadow_rays.size(), static_cast<double>(shadow_agree) / shadow_rays.size(),
      [&](std::size_t i) {
        const ShadowRay& s = shadow_rays[i];
        return world.visibility(s.from, s.to, false, s.leaving).is_black();
      },
      embree_occluded(escene),
      [&](std::size_t i) {
        return own.visibility(shadow_rays[i].from, shadow_rays[i].to).is_black();
      },
      nullptr, embree_occluded(robust), nullptr);

  nearest("diffuse", diffuse_rays);
  report_robust();
  std::printf(
      "\nshadow rays blocked: %.1f%%; ratio = ours / Embree (Mrays/s), scaling = ours all cores / "
      "1 thread\n",
      100.0 * blocked / std::max<std::size_t>(1, shadow_rays.size()));
  std::printf("1 thread: rays per second of thread CPU time; all cores: per second of wall time\n");
  std::printf("agree: hit or miss the same and, for hits, distance within 1e-4 relative\n");
  std::printf(
      "ours: the engine's World (Embree proposes, the double-precision test decides); own BVH: "
      "the same World with MeshTracing::OwnBvh; ratios against Embree\n");
  std::printf(
      "robust: Embree's watertight mode (RTC_SCENE_FLAG_ROBUST, which the engine's tracing "
      "uses), without and with the hit record; ratios ours / that\n");

  rtcReleaseScene(escene);
  rtcReleaseScene(robust);
  rtcReleaseDevice(device);
  return 0;
}
