// End-to-end across hosts: scripts/cluster makes three on this machine (network namespaces
// behind a bridge, an sshd in each under its own host name), and mpirun, run on the first,
// spreads the ranks over them with --hostfile. The scenes are on the file system every
// namespace sees, as on a cluster with a shared file system.
#include "cluster.h"
#include "harness.h"
#include "running.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <set>
#include <thread>

using namespace e2e;
using nlohmann::json;

namespace {

struct Cluster : DispatcherTest {
  Hosts hosts;

  void SetUp() override {
    DispatcherTest::SetUp();
    ASSERT_TRUE(hosts.up(3, ::testing::UnitTest::GetInstance()->current_test_info()->name(), dir));
    std::printf("%scluster up 3: %.2f s\n", hosts.up_log.c_str(), hosts.up_seconds);
  }
  void TearDown() override {
    EXPECT_TRUE(hosts.down(dir));
    DispatcherTest::TearDown();
  }

  Result mpirun_on_cluster(const std::vector<std::string>& command, int np,
                           const std::string& only = "") {
    return run(hosts.mpirun(np, only) + command, dir);
  }
  Result render_on_cluster(const std::vector<std::string>& args) {
    return mpirun_on_cluster(std::vector<std::string>{kBinary.string(), "render"} + args, 3);
  }

  // The cluster's image against one process's, and every worker on a host of its own.
  void expect_like_one_process(const std::vector<std::string>& job, const std::string& ext) {
    Result one = render(0, job + std::vector<std::string>{"-o", "one." + ext});
    ASSERT_EQ(one.code, 0) << one.err;
    Result many = render_on_cluster(job + std::vector<std::string>{"-o", "cluster." + ext});
    ASSERT_EQ(many.code, 0) << many.out << many.err;
    Image a = read_image(dir / ("one." + ext)), b = read_image(dir / ("cluster." + ext));
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.channels, b.channels);
    EXPECT_TRUE(a.pixels == b.pixels) << "the cluster's image differs from one process's";
    double sum = 0;
    for (float v : a.pixels) sum += v;
    EXPECT_GT(sum, 0) << "the image is black";

    json rep = json::parse(slurp(dir / ("cluster." + ext + ".report.json")));
    EXPECT_EQ(rep["ranks"], 3);
    std::set<std::string> names;
    for (auto& w : rep["workers"]) {
      std::string host = w["host"];
      EXPECT_TRUE(host == "node1" || host == "node2" || host == "node3") << host;
      names.insert(host);
    }
    EXPECT_GE(names.size(), 2u) << rep["workers"].dump();
  }
};

const char* kPovScene = R"(#include "colors.inc"
camera { location <0, 2, -6> look_at <0, 0.6, 0> angle 50 }
light_source { <4, 6, -5> color White }
plane { y, 0 pigment { checker color rgb 0.9 color rgb 0.2 scale 0.7 } finish { reflection 0.1 } }
sphere { <-1.3, 0.8, 0> 0.8 pigment { Red } finish { phong 0.8 } }
box { <0.9, 0, -1.2> <2.0, 1.1, -0.1> rotate y*25 pigment { color rgb <0.2, 0.4, 1> } }
)";

}  // namespace

// Each rank runs on the host the hostfile gives it, under that host's name. Prints what a
// launch costs: one host (no ssh) against three (ssh logins and daemons on two more).
TEST_F(Cluster, EveryHostRunsARankUnderItsOwnName) {
  auto timed = [&](int np, const std::string& only, Result& r) {
    auto t0 = std::chrono::steady_clock::now();
    r = mpirun_on_cluster({"hostname"}, np, only);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  Result local, all;
  double t1 = timed(1, hosts.addresses[0] + ":1", local);
  ASSERT_EQ(local.code, 0) << local.err;
  EXPECT_EQ(trimmed(local.out), "node1");
  double t3 = timed(3, "", all);
  ASSERT_EQ(all.code, 0) << all.err;
  std::set<std::string> names;
  std::stringstream lines(all.out);
  for (std::string l; std::getline(lines, l);) names.insert(l);
  EXPECT_EQ(names, (std::set<std::string>{"node1", "node2", "node3"})) << all.out;
  // The two remote hosts are logged in to side by side.
  std::printf("mpirun hostname: 1 host %.2f s, 3 hosts %.2f s (+%.2f s for two remote hosts)\n", t1,
              t3, t3 - t1);
}

TEST_F(Cluster, BuiltinEngineRendersLikeOneProcess) {
  expect_like_one_process({(kSource / "jobs/scenes/demo.pov").string(), "--width", "64", "--height",
                           "48", "--spp", "4", "--bucket-size", "16", "--threads", "1"},
                          "exr");
}

TEST_F(Cluster, PovrayRendersLikeOneProcess) {
  write("scene.pov", kPovScene);
  expect_like_one_process({(dir / "scene.pov").string(), "--engine", "povray", "--width", "64",
                           "--height", "48", "--threads", "1"},
                          "png");
}

TEST_F(Cluster, BlenderRendersLikeOneProcess) {
  expect_like_one_process({(kSource / "jobs/blender/demo.blend").string(), "--width", "64",
                           "--height", "48", "--spp", "4", "--bucket-size", "16", "--threads", "1"},
                          "exr");
}

// A host cut off mid-job (its link down, its processes killed). Open MPI 4.1 either keeps the
// job alive across it (the rank is lost, its buckets go to the others; mpirun then exits 255 for
// the daemon it lost, once ssh's keep-alive gives up on the host) or ends the job; then
// the journal holds what was finished and --resume on the hosts left finishes the frame. Either
// way the frame is bit-identical to one process's and nothing finished is rendered twice.
TEST_F(Cluster, AHostCutMidJobLosesOnlyItsBuckets) {
  const std::vector<std::string> job{(kSource / "jobs/scenes/demo.pov").string(),
                                     "--width",
                                     "160",
                                     "--height",
                                     "120",
                                     "--spp",
                                     "32",
                                     "--bucket-size",
                                     "16",
                                     "--threads",
                                     "1",
                                     "--rank-timeout",
                                     "4"};
  ASSERT_EQ(render(0, job + std::vector<std::string>{"-o", "ref.exr", "--no-journal"}).code, 0);
  auto argv =
      hosts.mpirun(3) +
      std::vector<std::string>{"--mca", "orte_enable_recovery", "1", kBinary.string(), "render"} +
      job + std::vector<std::string>{"-o", "cut.exr"};
  Running r = start(argv, dir, dir / "cut.log");
  int killed = -1;
  auto cut_at = std::chrono::steady_clock::now();
  for (int i = 0; i < 1200 && killed < 0; ++i) {
    std::error_code ec;
    if (fs::file_size(dir / "cut.exr.journal", ec) >= 4000 && !ec) {
      cut_at = std::chrono::steady_clock::now();
      killed = hosts.cut(3, dir);
    }
    if (waitpid(r.pid, nullptr, WNOHANG) == r.pid) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_GT(killed, 0) << "the job ended before the host could be cut: " << slurp(dir / "cut.log");
  const int code = r.wait();
  const double ended =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - cut_at).count();
  const std::string log = slurp(dir / "cut.log");
  std::string outcome;
  if (fs::exists(dir / "cut.exr")) {  // mpirun may still report the lost daemon (exit 255)
    outcome = "survived (mpirun exit " + std::to_string(code) + ")";
    json rep = json::parse(slurp(dir / "cut.exr.report.json"));
    ASSERT_EQ(rep["lost_ranks"].size(), 1u) << log;
    EXPECT_EQ(rep["lost_ranks"][0]["host"], "node3");
    EXPECT_FALSE(fs::exists(dir / "cut.exr.journal"));
  } else {
    outcome = "ended with exit " + std::to_string(code) + ", resumed";
    ASSERT_TRUE(fs::exists(dir / "cut.exr.journal")) << log;
    EXPECT_FALSE(fs::exists(dir / "cut.exr"));
    auto t0 = std::chrono::steady_clock::now();
    Result resumed = mpirun_on_cluster(std::vector<std::string>{kBinary.string(), "render"} + job +
                                           std::vector<std::string>{"-o", "cut.exr", "--resume"},
                                       2, hosts.addresses[0] + ":1," + hosts.addresses[1] + ":1");
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    const double resume_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    json rep = json::parse(slurp(dir / "cut.exr.report.json"));
    const int total = int(rep["buckets"].size()), from_journal = rep["resumed_buckets"];
    int rendered = 0;
    for (auto& w : rep["workers"]) rendered += w["buckets"].get<int>();
    EXPECT_GT(from_journal, 0);
    EXPECT_EQ(from_journal + rendered, total);
    outcome += " (" + std::to_string(from_journal) + " of " + std::to_string(total) +
               " buckets from the journal, resume " + std::to_string(resume_s) + " s)";
  }
  Image a = read_image(dir / "ref.exr"), b = read_image(dir / "cut.exr");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(a.pixels == b.pixels) << "the frame differs from one process's";
  std::printf(
      "host cut: %d process(es) killed on node3; the job %s; mpirun returned %.2f s "
      "after the cut\n",
      killed, outcome.c_str(), ended);
}
