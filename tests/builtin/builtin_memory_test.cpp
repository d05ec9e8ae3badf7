// The built-in engine under a memory limit: a scene whose world (geometry, BVH) or photon map
// would take more is refused before it is built, bucket by bucket (a retryable error that says
// how much it needs); under the limit the pixels are those of a run without one.
#include "adapters/builtin/builtin_engine.h"
#include "adapters/builtin/render/photon_map.h"
#include "adapters/builtin/render/world.h"
#include "adapters/builtin/sdl/parser.h"
#include "dispatcher/core/memory.h"

#include <gtest/gtest.h>

#include <malloc.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace dispatcher::builtin {
namespace {
namespace fs = std::filesystem;

// A camera, a light and a mesh of n triangles (a strip of quads).
fs::path mesh_scene(int n) {
  std::ostringstream s;
  s << "camera { location <0, 0, -4> look_at <0, 0, 0> }\n"
       "light_source { <2, 4, -3> color rgb 1 }\nmesh {\n";
  for (int i = 0; i < n / 2; ++i) {
    const double x0 = -1 + 2.0 * i / (n / 2), x1 = -1 + 2.0 * (i + 1) / (n / 2);
    s << "triangle { <" << x0 << ", -1, 0>, <" << x1 << ", -1, 0>, <" << x0 << ", 1, 0> }\n"
      << "triangle { <" << x1 << ", -1, 0>, <" << x1 << ", 1, 0>, <" << x0 << ", 1, 0> }\n";
  }
  s << "pigment { color rgb <0.8, 0.5, 0.2> } }\n";
  const fs::path dir =
      fs::temp_directory_path() / ("builtin_memory_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / ("mesh" + std::to_string(n) + ".pov");
  std::ofstream(p) << s.str();
  return p;
}

EngineJob job_for(const fs::path& scene, std::uint64_t limit) {
  EngineJob job;
  job.scene = scene;
  job.width = 32, job.height = 24, job.spp = 2, job.threads = 1;
  job.memory_limit = limit;
  return job;
}

Bucket whole(const EngineJob& job) {
  Bucket b;
  b.frame = 1, b.rect = {0, 0, job.width, job.height}, b.sample_begin = 0, b.sample_end = job.spp;
  return b;
}

std::string render_error(Engine& e, const Bucket& b) {
  try {
    e.render(b);
  } catch (const FatalError& x) {
    return std::string("fatal: ") + x.what();
  } catch (const Error& x) {
    return x.what();
  }
  return "(rendered)";
}

}  // namespace

TEST(BuiltinMemory, ASceneOverTheLimitIsRefusedBucketByBucketSayingWhatItNeeds) {
  const fs::path scene = mesh_scene(20000);
  Parser parser;
  const World::Bytes need = World::bytes_for(parser.parse_file(scene));
  EXPECT_GT(need.geometry, 20000u * sizeof(Primitive));
  EXPECT_GT(need.bvh, 20000u * 2 * sizeof(std::uint32_t));
  BuiltinEngine engine;
  const EngineJob job = job_for(scene, 4 << 20);
  engine.prepare(job);  // not a bad scene: prepare succeeds, every bucket fails
  const std::string error = render_error(engine, whole(job));
  EXPECT_EQ(error.rfind("builtin: out of memory (limit 4 MiB): the scene needs ", 0), 0u) << error;
  EXPECT_NE(error.find("geometry " + format_bytes(need.geometry)), std::string::npos) << error;
  EXPECT_NE(error.find("BVH " + format_bytes(need.bvh)), std::string::npos) << error;
  EXPECT_EQ(render_error(engine, whole(job)), error);  // and again, for each retry
}

TEST(BuiltinMemory, UnderTheLimitThePixelsAreThoseOfARunWithoutOne) {
  const fs::path scene = mesh_scene(2000);
  BuiltinEngine limited, free;
  limited.prepare(job_for(scene, 64 << 20));
  free.prepare(job_for(scene, 0));
  const EngineJob job = job_for(scene, 0);
  EXPECT_EQ(limited.render(whole(job)).pixels, free.render(whole(job)).pixels);
}

TEST(BuiltinMemory, ThePhotonMapCountsToo) {
  const fs::path scene = fs::path(DISPATCHER_SOURCE_DIR) / "jobs/scenes/caustic.pov";
  EngineJob job = job_for(scene, 8 << 20);
  job.options.values["photons"] = 200000LL;
  BuiltinEngine engine;
  engine.prepare(job);
  const std::string error = render_error(engine, whole(job));
  // 200000 photons of 72 bytes, twice while they are gathered, and the search tree and the
  // estimates beside them.
  EXPECT_NE(error.find("out of memory (limit 8 MiB)"), std::string::npos) << error;
  EXPECT_EQ(PhotonMap::bytes_for(200000), 200000u * 236);
  EXPECT_NE(error.find("photon map " + format_bytes(PhotonMap::bytes_for(200000))),
            std::string::npos)
      << error;
  job.options.values["photons"] = 20000LL;  // a tenth fits
  engine.prepare(job);
  EXPECT_EQ(render_error(engine, whole(job)), "(rendered)");
}

// What World::bytes_for counts bounds what a built world keeps (measured by the allocator),
// and is not far above it: the peak of the build is counted, two copies of the primitives.
TEST(BuiltinMemory, TheCountBoundsWhatTheWorldHolds) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer's allocator does not keep glibc's statistics";
#else
  Parser parser;
  const Scene s = parser.parse_file(mesh_scene(100000));
  const World::Bytes need = World::bytes_for(s);
  const std::size_t before = mallinfo2().uordblks;
  auto world = std::make_unique<World>(s, 32, 24);
  const std::size_t held = mallinfo2().uordblks - before;
  std::printf("world of 100000 triangles: counted %llu bytes, holds %zu\n",
              (unsigned long long)(need.geometry + need.bvh), held);
  EXPECT_GE(need.geometry + need.bvh, held);
  EXPECT_LE(need.geometry + need.bvh, 4 * held);
#endif
}

// The same for the photon map: what PhotonMap::bytes_for counts for the photons it stored
// bounds what the map keeps once built, which is not far below it (the count adds the
// build's second copy and scratch).
TEST(BuiltinMemory, TheCountBoundsWhatThePhotonMapHolds) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer's allocator does not keep glibc's statistics";
#else
  Parser parser;
  parser.set_image_size(32, 24);
  const World world(parser.parse_file(fs::path(DISPATCHER_SOURCE_DIR) / "jobs/scenes/caustic.pov"),
                    32, 24);
  PhotonSettings settings;
  settings.count = 200000;
  // In use from the heap and in chunks of their own (glibc maps large blocks, until a freed
  // one raises its threshold).
  auto in_use = [] {
    const auto m = mallinfo2();
    return m.uordblks + m.hblkhd;
  };
  const std::size_t before = in_use();
  auto map = std::make_unique<PhotonMap>(world, settings);
  const std::size_t held = in_use() - before;
  const std::uint64_t counted = PhotonMap::bytes_for(map->size());
  std::printf("photon map of %zu photons: counted %llu bytes, holds %zu\n", map->size(),
              (unsigned long long)counted, held);
  EXPECT_GE(counted, held);
  EXPECT_LE(counted, 3 * held);
#endif
}

}  // namespace dispatcher::builtin
