// End-to-end across hosts: scripts/cluster makes three on this machine (network namespaces
// behind a bridge, an sshd in each under its own host name), and mpirun, run on the first,
// spreads the ranks over them with --hostfile. The scenes are on the file system every
// namespace sees, as on a cluster with a shared file system.
#include "cluster.h"
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <set>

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

  // mpirun on the first host over `only` (--host) or the hostfile; bounded, so a hung
  // launch fails the test instead of the suite.
  Result mpirun_on_cluster(const std::vector<std::string>& command, int np,
                           const std::string& only = "") {
    std::vector<std::string> argv =
        hosts.on_first() + std::vector<std::string>{"timeout", "-k", "5", "150", "mpirun",
                                                    "--allow-run-as-root", "-np", std::to_string(np)};
    if (only.empty()) argv = argv + std::vector<std::string>{"--hostfile", hosts.hostfile.string()};
    else argv = argv + std::vector<std::string>{"--host", only};
    argv = argv + std::vector<std::string>{"--mca", "plm_rsh_agent", hosts.agent, "--mca", "btl",
                                           "tcp,self", "--mca", "btl_tcp_if_include", hosts.net,
                                           "--mca", "oob_tcp_if_include", hosts.net};
    return run(argv + command, dir);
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
  std::printf("mpirun hostname: 1 host %.2f s, 3 hosts %.2f s (+%.2f s for two remote hosts)\n",
              t1, t3, t3 - t1);
}

TEST_F(Cluster, BuiltinEngineRendersLikeOneProcess) {
  expect_like_one_process({(kSource / "jobs/scenes/demo.pov").string(), "--width", "64",
                           "--height", "48", "--spp", "4", "--bucket-size", "16", "--threads", "1"},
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
