// End-to-end: the schedules under the real mpirun (the same pixels whichever), the report's
// time breakdown and charts, emulated speeds, and the simulator against a real run.
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <thread>

using namespace e2e;
using nlohmann::json;

namespace {

const fs::path kScene = kSource / "jobs/scenes/demo.pov";

struct Schedules : DispatcherTest {
  std::vector<std::string> small(const std::string& out) {
    return {kScene.string(), "-o", out,           "--width", "64", "--height", "48", "--spp", "4",
            "--bucket-size", "16", "--no-journal"};
  }
  json report(const std::string& out) { return json::parse(slurp(dir / (out + ".report.json"))); }
};

}  // namespace

TEST_F(Schedules, EveryPolicyGivesTheSameImageAndTheReportShowsWhereTheTimeWent) {
  Image first;
  for (std::string policy : {"sequential", "cost", "split", "duplicate"}) {
    const std::string out = policy + ".exr";
    // One slow rank of three: the tail is where the policies differ.
    auto r = render(4, small(out) + std::vector<std::string>{"--schedule", policy,
                                                             "--emulate-speeds", "1,1,0.2"});
    ASSERT_EQ(r.code, 0) << r.err;
    Image img = read_image(dir / out);
    ASSERT_TRUE(img.ok());
    if (!first.ok()) first = img;
    EXPECT_TRUE(img.pixels == first.pixels) << policy << " differs from sequential";
    json rep = report(out);
    EXPECT_EQ(rep["job"]["schedule"], policy);
    int whole = 0;
    for (auto& b : rep["buckets"]) whole += !b.contains("part_of");
    EXPECT_EQ(whole, 12) << policy;
    ASSERT_EQ(rep["workers"].size(), 3u);
    for (auto& w : rep["workers"]) {
      for (auto* k : {"busy_seconds", "startup_seconds", "transfer_seconds", "waiting_seconds"})
        EXPECT_GE(w[k].get<double>(), 0) << k;
      EXPECT_GT(w["busy_seconds"].get<double>(), 0);
    }
    // The charts, named in the report for a page to show.
    for (auto* k : {"complexity", "nodes", "timeline", "buckets_per_rank"}) {
      const fs::path png = rep["images"][k].get<std::string>();
      Image chart = read_image(png);
      EXPECT_TRUE(chart.ok()) << k << ": " << png;
    }
  }
}

// Duplicate with one very slow rank: the fast rank renders the slow one's bucket again at the
// tail, and the slow rank's copy is cancelled (not rendered to its end and dropped).
TEST_F(Schedules, ALosingCopyIsCancelledNotRenderedToItsEnd) {
  ASSERT_EQ(render(0, small("ref.exr")).code, 0);
  auto r = render(
      3, small("dup.exr") + std::vector<std::string>{"--schedule", "duplicate", "--emulate-speeds",
                                                     "1,0.002", "--emulate-factor", "8"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(read_image(dir / "dup.exr").pixels == read_image(dir / "ref.exr").pixels);
  json rep = report("dup.exr");
  ASSERT_EQ(rep["workers"].size(), 2u);
  int cancelled = 0;
  for (auto& w : rep["workers"]) cancelled += w["cancelled_buckets"].get<int>();
  EXPECT_GE(cancelled, 1) << rep["workers"];
  EXPECT_TRUE(rep["dropped"].empty()) << rep["dropped"];
  EXPECT_EQ(rep["duplicate_results"], 0);
}

TEST_F(Schedules, ABadScheduleOrCostReportIsRefusedByName) {
  auto r = render(0, small("a.png") + std::vector<std::string>{"--schedule", "fastest"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("schedule"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("sequential, cost, split or duplicate"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "a.png"));
  write("bad.json", "{ not json");
  r = render(0, small("b.png") + std::vector<std::string>{"--schedule", "cost", "--costs-from",
                                                          (dir / "bad.json").string()});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("costs_from"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "b.png"));
}

TEST_F(Schedules, EmulatedSpeedsPrintTheFactorAndRefuseTooMuchDemand) {
  auto r = render(3, small("e.png") + std::vector<std::string>{"--emulate-speeds", "1,0.5"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("factor F = "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("CPU demand"), std::string::npos) << r.err;
  r = render(3, small("f.png") +
                    std::vector<std::string>{"--emulate-speeds", "1,1", "--emulate-factor", "4"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("factor F = 4.000, CPU demand 0.50"), std::string::npos) << r.err;
  // Far more demand than any host's cores.
  r = render(3, small("g.png") + std::vector<std::string>{"--emulate-speeds", "100000,100000",
                                                          "--emulate-factor", "1"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("emulate_factor"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("more than this host's"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "g.png"));
}

// One validation of the simulator (scripts/validate-simulator runs six and prints the exact
// errors): a two-rank run's report predicts a three-rank run with other speeds and another
// bucket size. The bound is generous (the machine is shared); the script holds the real one.
TEST_F(Schedules, TheSimulatorPredictsAnotherRunFromARecordedReport) {
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  const std::string factor = std::to_string(8 * cores);  // demand well under the cores
  std::vector<std::string> job{
      kScene.string(), "--width", "96",           "--height",         "72",
      "--spp",         "32",      "--no-journal", "--emulate-factor", factor};
  auto r = render(3, job + std::vector<std::string>{"-o", "calib.png", "--bucket-size", "16",
                                                    "--emulate-speeds", "1,1"});
  ASSERT_EQ(r.code, 0) << r.err;
  r = render(
      4, job + std::vector<std::string>{"-o", "mix.png", "--bucket-size", "24", "--emulate-speeds",
                                        "1,0.5,0.25", "--schedule", "split"});
  ASSERT_EQ(r.code, 0) << r.err;
  const double measured = report("mix.png")["frames_seconds"];
  const double f = std::stod(factor);
  auto sim =
      run({kBinary.string(), "simulate", (dir / "calib.png.report.json").string(), "--speeds",
           std::to_string(1 / f) + "," + std::to_string(0.5 / f) + "," + std::to_string(0.25 / f),
           "--bucket-size", "24", "--schedule", "split", "--json"},
          dir);
  ASSERT_EQ(sim.code, 0) << sim.err;
  const double predicted = json::parse(sim.out)["makespan_seconds"];
  EXPECT_GT(predicted, 0.3 * measured) << "predicted " << predicted << " s, measured " << measured;
  EXPECT_LT(predicted, 3.0 * measured) << "predicted " << predicted << " s, measured " << measured;

  // Replays with run-to-run noise in the costs: a median and a spread, the same for a seed.
  std::vector<std::string> noisy{kBinary.string(),
                                 "simulate",
                                 (dir / "calib.png.report.json").string(),
                                 "--speeds",
                                 "1,0.5,0.25",
                                 "--cost-noise",
                                 "0.1",
                                 "--replays",
                                 "9",
                                 "--json"};
  auto a = run(noisy, dir), b = run(noisy, dir);
  ASSERT_EQ(a.code, 0) << a.err;
  const json ja = json::parse(a.out), jb = json::parse(b.out);
  EXPECT_EQ(ja["replays"], 9);
  EXPECT_EQ(ja["makespan_seconds"], jb["makespan_seconds"]);
  EXPECT_LE(ja["makespan_p10_seconds"], ja["makespan_seconds"]);
  EXPECT_LE(ja["makespan_seconds"], ja["makespan_p90_seconds"]);
  EXPECT_LT(ja["makespan_p10_seconds"], ja["makespan_p90_seconds"]) << ja;
  auto bad = run(
      {kBinary.string(), "simulate", (dir / "calib.png.report.json").string(), "--replays", "0"},
      dir);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--replays: at least one"), std::string::npos) << bad.err;

  // And the advice over a few rank counts: a table, a plot and a page.
  auto adv = run({kBinary.string(), "simulate", (dir / "calib.png.report.json").string(),
                  "--advise", "--ranks-range", "2-16", "--bucket-sizes", "8,16", "--advice-out",
                  (dir / "advice").string()},
                 dir);
  ASSERT_EQ(adv.code, 0) << adv.err;
  EXPECT_NE(adv.out.find("efficiency"), std::string::npos) << adv.out;
  EXPECT_TRUE(read_image(dir / "advice.png").ok());
  const std::string page = slurp(dir / "advice.html");
  EXPECT_NE(page.find("<img src=\"advice.png\""), std::string::npos);
  EXPECT_NE(page.find("ranks"), std::string::npos);
}
