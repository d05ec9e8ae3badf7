// --engine-memory-limit on real runs (real mpirun, real POV-Ray, Blender and the built-in engine;
// a stand-in `povray` where one rank's engine must be forced over the limit): a scene that needs
// more fails with "out of memory (limit ...)" and the job ends with that error, or the bucket is
// retried on another rank; under a normal limit the image is bit-identical to a run without
// one; the report gives every worker's peak resident memory and its engine processes'.
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>

#include <cstdio>

using namespace e2e;
using nlohmann::json;

namespace {

// About 320 MiB resident in POV-Ray's parser (an array of 40 million pointers) when `Big` is
// declared; a plain scene otherwise.
const char* kScene = R"(#ifdef (Big) #declare Hog = array[40000000]; #end
camera { location <0, 1.5, -5> look_at <0, 0.5, 0> angle 45 }
light_source { <3, 5, -4> color rgb 1 }
plane { y, 0 pigment { checker color rgb 0.8 color rgb 0.3 } }
sphere { <0, 0.7, 0> 0.7 pigment { color rgb <0.9, 0.3, 0.1> } finish { phong 0.6 } }
)";

struct Memory : DispatcherTest {
  void SetUp() override {
    DispatcherTest::SetUp();
    write("scene.pov", kScene);
    write("big.pov", std::string("#declare Big = 1;\n") + kScene);
  }
  bool same_pixels(const std::string& a, const std::string& b) {
    Image x = read_image(dir / a), y = read_image(dir / b);
    return x.ok() && x.width == y.width && x.height == y.height && x.channels == y.channels &&
           x.pixels == y.pixels;
  }
  json report(const std::string& out) { return json::parse(slurp(dir / (out + ".report.json"))); }
  // A small render of `scene` (64x48, 4 spp) to `out`, with `options`.
  Result small(int np, const fs::path& scene, const std::string& out,
               const std::vector<std::string>& options = {}) {
    return render(np, std::vector<std::string>{scene.string(), "-o", out, "--width", "64",
                                               "--height", "48", "--spp", "4"} +
                          options);
  }
  std::vector<std::string> pov_job(const std::string& scene, const std::string& out,
                                   int width = 96) {
    return {scene,      "--engine", "povray",        "-o", out, "--width", std::to_string(width),
            "--height", "64",       "--bucket-size", "32"};
  }
  // `scene` under mpirun: over the limit `over` the job fails saying `says`; under `under` the
  // image is bit-identical to a run without a limit. The report of the latter.
  json over_and_under(const fs::path& scene, const std::string& tile, const std::string& over,
                      const std::string& says, const std::string& under) {
    const std::vector<std::string> tiles{"--bucket-size", tile};
    auto failed = small(3, scene, "over.exr",
                        tiles + std::vector<std::string>{"--engine-memory-limit", over});
    EXPECT_NE(failed.code, 0);
    EXPECT_NE(failed.err.find(says), std::string::npos) << failed.err;
    EXPECT_FALSE(fs::exists(dir / "over.exr"));
    EXPECT_EQ(small(3, scene, "ref.exr", tiles).code, 0);
    auto limited = small(3, scene, "under.exr",
                         tiles + std::vector<std::string>{"--engine-memory-limit", under});
    EXPECT_EQ(limited.code, 0) << limited.err;
    EXPECT_TRUE(same_pixels("under.exr", "ref.exr"));
    return report("under.exr");
  }
  // Every worker's peaks are in the report (and printed, for the record).
  void expect_peaks(const json& rep, const std::string& what, std::uint64_t engine_at_least) {
    ASSERT_FALSE(rep["workers"].empty());
    for (auto& w : rep["workers"]) {
      const auto self = w["peak_rss_bytes"].get<std::uint64_t>();
      const auto engine = w["engine_peak_rss_bytes"].get<std::uint64_t>();
      std::printf("%s: rank %d peak_rss_bytes %llu, engine_peak_rss_bytes %llu\n", what.c_str(),
                  w["rank"].get<int>(), (unsigned long long)self, (unsigned long long)engine);
      EXPECT_GT(self, 0u) << w;
      EXPECT_GE(engine, engine_at_least) << w;
    }
  }
};

}  // namespace

TEST_F(Memory, APovrayScenePastTheLimitEndsTheJobWithTheOutOfMemoryError) {
  auto r = render(
      3, pov_job("big.pov", "big.png") + std::vector<std::string>{"--engine-memory-limit", "64M"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("out of memory (limit 64 MiB)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("resident when it was killed"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "big.png"));
  // The same scene without the limit renders (this machine has the memory).
  auto free = render(0, pov_job("big.pov", "free.png", 32));
  EXPECT_EQ(free.code, 0) << free.err;
}

TEST_F(Memory, UnderANormalLimitPovraysImageIsBitIdenticalAndThePeaksAreReported) {
  ASSERT_EQ(render(3, pov_job("scene.pov", "ref.png")).code, 0);
  auto r = render(
      3, pov_job("scene.pov", "lim.png") + std::vector<std::string>{"--engine-memory-limit", "1G"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(same_pixels("lim.png", "ref.png"));
  json rep = report("lim.png");
  EXPECT_EQ(rep["job"]["engine_memory_limit"].get<std::uint64_t>(), std::uint64_t(1) << 30);
  EXPECT_EQ(rep["workers"].size(), 2u);
  expect_peaks(rep, "povray", 1 << 20);  // a POV-Ray holds megabytes
  // The page's per-rank table shows them.
  const std::string page = slurp(dir / "lim.png.report.html");
  EXPECT_NE(page.find("<th>peak RSS</th><th>engine peak RSS</th>"), std::string::npos);
}

TEST_F(Memory, OneRanksEngineOverTheLimitIsRetriedElsewhereAndBlocklisted) {
  ASSERT_EQ(render(0, pov_job("scene.pov", "ref.png", 192)).code, 0);
  // Rank 1's POV-Ray parses the memory-hungry variant of the scene; the others the plain one.
  write("bin/povray",
        "#!/bin/sh\n[ \"$OMPI_COMM_WORLD_RANK\" = 1 ] && exec /usr/bin/povray \"$@\" "
        "Declare=Big=1\nexec /usr/bin/povray \"$@\"\n");
  chmod((dir / "bin/povray").c_str(), 0755);
  const std::string path = (dir / "bin").string() + ":" + std::getenv("PATH");
  auto r = render(
      3,
      pov_job("scene.pov", "one.png", 192) +
          std::vector<std::string>{"--engine-memory-limit", "64M", "--set", "povray.sandbox=false"},
      {{"PATH", path}});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("out of memory (limit 64 MiB)"), std::string::npos) << r.err;
  EXPECT_TRUE(same_pixels("one.png", "ref.png"));
  json rep = report("one.png");
  ASSERT_EQ(rep["blocklisted"].size(), 1u) << rep["blocklisted"];
  EXPECT_EQ(rep["blocklisted"][0]["rank"], 1);
  EXPECT_NE(rep["blocklisted"][0]["reason"].get<std::string>().find("out of memory (limit 64 MiB)"),
            std::string::npos);
  for (auto& b : rep["buckets"]) EXPECT_NE(b["rank"], 1);
}

TEST_F(Memory, ABuiltinScenePastTheLimitIsRefusedAndUnderItRendersTheSame) {
  // 200000 photons take 45.0 MiB in the map alone.
  json rep = over_and_under(kSource / "jobs/scenes/caustic.pov", "16", "16M",
                            "builtin: out of memory (limit 16 MiB): the scene needs", "1G");
  expect_peaks(rep, "builtin", 0);
  for (auto& w : rep["workers"]) EXPECT_EQ(w["engine_peak_rss_bytes"], 0);  // none ran
}

TEST_F(Memory, BlenderPastTheLimitIsAClearErrorAndUnderItsPeakIsReported) {
  json rep = over_and_under(kSource / "jobs/blender/demo.blend", "32", "48M",
                            "out of memory (limit 48 MiB)", "2G");
  expect_peaks(rep, "blender", 48 << 20);  // Blender holds more than that
}
