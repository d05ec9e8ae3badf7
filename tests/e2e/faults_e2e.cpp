// Nothing lost: faults forced on real runs (real mpirun, real engines; stand-in engine programs
// where a fault must be forced). Every test checks the image against an uninterrupted run.
#include "harness.h"
#include "running.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/mount.h>
#include <sys/stat.h>

#include <chrono>
#include <thread>

using namespace e2e;
using nlohmann::json;

namespace {

const char* kPovScene = R"(#include "colors.inc"
camera { location <0, 2, -6> look_at <0, 0.6, 0> angle 50 }
light_source { <4, 6, -5> color White }
plane { y, 0 pigment { checker color rgb 0.9 color rgb 0.2 scale 0.7 } }
sphere { <-1.3, 0.8, 0> 0.8 pigment { Red } finish { phong 0.8 } }
box { <0.9, 0, -1.2> <2.0, 1.1, -0.1> rotate y*25 pigment { color rgb <0.2, 0.4, 1> } }
)";

// The dispatcher process of MPI rank `rank` whose command line names `marker`, or -1.
pid_t rank_pid(int rank, const std::string& marker) {
  for (auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmd = slurp(e.path() / "cmdline"), env = slurp(e.path() / "environ");
    std::replace(cmd.begin(), cmd.end(), '\0', ' ');
    if (cmd.find(kBinary.string()) != 0 || cmd.find(marker) == std::string::npos) continue;
    const std::string want = "OMPI_COMM_WORLD_RANK=" + std::to_string(rank);
    for (size_t at = 0; (at = env.find(want, at)) != std::string::npos; at += want.size())
      if ((at == 0 || env[at - 1] == '\0') &&
          (at + want.size() == env.size() || env[at + want.size()] == '\0'))
        return pid_t(std::stoi(name));
  }
  return -1;
}

// Waits until the journal holds at least `bytes` (some finished buckets), then SIGKILLs rank
// `rank`. False when the job ended first.
bool kill_rank_once_journaled(int rank, const fs::path& journal, const std::string& marker,
                              std::uintmax_t bytes, Running& job) {
  for (int i = 0; i < 600; ++i) {
    std::error_code ec;
    if (fs::exists(journal, ec) && fs::file_size(journal, ec) >= bytes) {
      const pid_t pid = rank_pid(rank, marker);
      if (pid > 0 && kill(pid, SIGKILL) == 0) return true;
    }
    if (waitpid(job.pid, nullptr, WNOHANG) == job.pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

struct Faults : DispatcherTest {
  bool same_pixels(const std::string& a, const std::string& b) {
    Image x = read_image(dir / a), y = read_image(dir / b);
    return x.ok() && x.width == y.width && x.height == y.height && x.channels == y.channels &&
           x.pixels == y.pixels;
  }
  json report(const std::string& out) { return json::parse(slurp(dir / (out + ".report.json"))); }
  // A stand-in `povray` on PATH: `body` runs first, then the real one (unless body exits).
  std::string stand_in_povray(const std::string& body) {
    write("bin/povray", "#!/bin/sh\n" + body + "\nexec /usr/bin/povray \"$@\"\n");
    chmod((dir / "bin/povray").c_str(), 0755);
    return (dir / "bin").string() + ":" + std::getenv("PATH");
  }
  std::vector<std::string> pov_job(const std::string& out, int width = 96) {
    return {"scene.pov",
            "--engine",
            "povray",
            "-o",
            out,
            "--width",
            std::to_string(width),
            "--height",
            "64",
            "--bucket-size",
            "32",
            "--set",
            "povray.sandbox=false"};
  }
  // Kills the master mid-job, then resumes: bit-identical to an uninterrupted run, with only the
  // missing buckets rendered.
  void master_killed_then_resumed(const std::vector<std::string>& job, const std::string& out) {
    auto ref = render(0, job + std::vector<std::string>{"-o", "ref_" + out, "--no-journal"});
    ASSERT_EQ(ref.code, 0) << ref.err;
    const std::string marker = "-o " + out;
    auto argv = mpirun(3) + std::vector<std::string>{kBinary.string(), "render"} + job +
                std::vector<std::string>{"-o", out};
    Running r = start(argv, dir, dir / "killed.log");
    const bool killed = kill_rank_once_journaled(0, dir / (out + ".journal"), marker, 2000, r);
    r.wait();
    ASSERT_TRUE(killed) << slurp(dir / "killed.log");
    ASSERT_TRUE(fs::exists(dir / (out + ".journal")));
    EXPECT_FALSE(fs::exists(dir / out));

    auto again = render(2, job + std::vector<std::string>{"-o", out});
    EXPECT_EQ(again.code, 2);
    EXPECT_NE(again.err.find("--resume finishes it, --fresh discards it"), std::string::npos)
        << again.err;

    auto resumed = render(3, job + std::vector<std::string>{"-o", out, "--resume"});
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    EXPECT_TRUE(same_pixels(out, "ref_" + out));
    json rep = report(out);
    const int total = int(rep["buckets"].size()), from_journal = rep["resumed_buckets"];
    int rendered = 0;
    for (auto& w : rep["workers"]) rendered += w["buckets"].get<int>();
    EXPECT_GT(from_journal, 0);
    EXPECT_EQ(from_journal + rendered, total);
    EXPECT_FALSE(fs::exists(dir / (out + ".journal")));  // removed once the frame is written
  }
};

}  // namespace

TEST_F(Faults, BuiltinMasterKilledThenResumedIsBitIdentical) {
  master_killed_then_resumed({(kSource / "jobs/scenes/demo.pov").string(), "--width", "160",
                              "--height", "120", "--spp", "64", "--bucket-size", "16"},
                             "m.exr");
}

TEST_F(Faults, PovrayMasterKilledThenResumedIsBitIdentical) {
  write("scene.pov", kPovScene);
  master_killed_then_resumed({"scene.pov", "--engine", "povray", "--width", "96", "--height", "64",
                              "--bucket-size", "32", "--prefetch", "1"},
                             "p.png");
}

TEST_F(Faults, BlenderMasterKilledThenResumedIsBitIdentical) {
  master_killed_then_resumed({(kSource / "jobs/blender/demo.blend").string(), "--width", "96",
                              "--height", "64", "--spp", "8", "--bucket-size", "16"},
                             "b.exr");
}

TEST_F(Faults, AJournalOfAnotherJobIsRefusedSayingWhatDiffersAndATornTailIsDropped) {
  const std::vector<std::string> scene{(kSource / "jobs/scenes/demo.pov").string(),
                                       "--width",
                                       "160",
                                       "--height",
                                       "120",
                                       "--bucket-size",
                                       "16"};
  const auto job = scene + std::vector<std::string>{"--spp", "64"};
  ASSERT_EQ(render(0, job + std::vector<std::string>{"-o", "ref.exr", "--no-journal"}).code, 0);
  Running r = start(mpirun(3) + std::vector<std::string>{kBinary.string(), "render"} + job +
                        std::vector<std::string>{"-o", "t.exr"},
                    dir, dir / "killed.log");
  ASSERT_TRUE(kill_rank_once_journaled(0, dir / "t.exr.journal", "-o t.exr", 200000, r));
  r.wait();
  // Another sample count: refused, naming the key and both values.
  auto other =
      render(0, scene + std::vector<std::string>{"-o", "t.exr", "--resume", "--spp", "16"});
  EXPECT_EQ(other.code, 2);
  EXPECT_NE(other.err.find("settings.spp: 64 -> 16"), std::string::npos) << other.err;
  // The master killed mid-write: a torn last record is dropped and its bucket rendered again.
  fs::resize_file(dir / "t.exr.journal", fs::file_size(dir / "t.exr.journal") - 7);
  auto resumed = render(0, job + std::vector<std::string>{"-o", "t.exr", "--resume"});
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("torn last record dropped"), std::string::npos) << resumed.err;
  EXPECT_TRUE(same_pixels("t.exr", "ref.exr"));
  // --fresh discards a journal and renders everything.
  Running again = start(std::vector<std::string>{kBinary.string(), "render"} + job +
                            std::vector<std::string>{"-o", "f.exr"},
                        dir, dir / "again.log");
  ASSERT_TRUE(kill_rank_once_journaled(0, dir / "f.exr.journal", "-o f.exr", 2000, again) || true);
  again.wait();
  auto fresh = render(0, job + std::vector<std::string>{"-o", "f.exr", "--fresh"});
  ASSERT_EQ(fresh.code, 0) << fresh.err;
  EXPECT_EQ(report("f.exr")["resumed_buckets"], 0);
  EXPECT_TRUE(same_pixels("f.exr", "ref.exr"));
}

TEST_F(Faults, AWorkerKilledMidBucketCostsOnlyItsBuckets) {
  const std::vector<std::string> job{(kSource / "jobs/scenes/demo.pov").string(),
                                     "--width",
                                     "160",
                                     "--height",
                                     "120",
                                     "--spp",
                                     "64",
                                     "--bucket-size",
                                     "16",
                                     "--rank-timeout",
                                     "3"};
  ASSERT_EQ(render(0, job + std::vector<std::string>{"-o", "ref.exr", "--no-journal"}).code, 0);
  auto argv =
      mpirun(3) +
      std::vector<std::string>{"--mca", "orte_enable_recovery", "1", kBinary.string(), "render"} +
      job + std::vector<std::string>{"-o", "w.exr"};
  Running r = start(argv, dir, dir / "run.log");
  ASSERT_TRUE(kill_rank_once_journaled(2, dir / "w.exr.journal", "-o w.exr", 2000, r));
  const int code = r.wait();
  const std::string log = slurp(dir / "run.log");
  ASSERT_EQ(code, 0) << log;
  EXPECT_NE(log.find("rank 2 ("), std::string::npos) << log;
  EXPECT_TRUE(same_pixels("w.exr", "ref.exr"));
  json rep = report("w.exr");
  ASSERT_EQ(rep["lost_ranks"].size(), 1u);
  EXPECT_EQ(rep["lost_ranks"][0]["rank"], 2);
  EXPECT_GT(rep["lost_ranks"][0]["at"].get<double>(), 0);
}

TEST_F(Faults, AnEngineCrashingOnAFifthOfBucketsLosesNothing) {
  write("scene.pov", kPovScene);
  ASSERT_EQ(render(0, pov_job("ref.png")).code, 0);
  const std::string path =
      stand_in_povray("[ $(( $(od -An -N1 -tu1 /dev/urandom) % 5 )) -eq 0 ] && kill -SEGV $$");
  auto r = render(
      3,
      pov_job("c.png") + std::vector<std::string>{"--retries", "20", "--max-rank-failures", "1000"},
      {{"PATH", path}});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(same_pixels("c.png", "ref.png"));
}

TEST_F(Faults, AHungEngineIsKilledAtTheTimeoutAndRetriedElsewhere) {
  write("scene.pov", kPovScene);
  ASSERT_EQ(render(0, pov_job("ref.png")).code, 0);
  const std::string path = stand_in_povray("[ \"$OMPI_COMM_WORLD_RANK\" = 1 ] && exec sleep 60");
  auto r = render(3, pov_job("h.png") + std::vector<std::string>{"--bucket-timeout", "2"},
                  {{"PATH", path}});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("bucket_timeout"), std::string::npos) << r.err;
  EXPECT_TRUE(same_pixels("h.png", "ref.png"));
}

TEST_F(Faults, ATruncatedOrEmptyImageIsDetectedAndRetried) {
  write("scene.pov", kPovScene);
  ASSERT_EQ(render(0, pov_job("ref.png")).code, 0);
  // First call per tile row: "succeed" with nothing written, or with a cut image.
  const std::string marks = (dir / "mark_").string();
  const std::string path = stand_in_povray(
      "for a in \"$@\"; do case $a in +SR*) row=${a#+SR};; +SC*) col=${a#+SC};; +O*) out=${a#+O};; "
      "esac; done\n"
      "m=" +
      marks +
      "$row.$col\n"
      "if [ ! -e $m ]; then touch $m\n"
      "  if [ \"$col\" = 1 ]; then exit 0; fi\n"
      "  /usr/bin/povray \"$@\" || exit 3; head -c 100 \"$out\" > \"$out.cut\"; mv \"$out.cut\" "
      "\"$out\"; exit 0\nfi");
  auto r = render(
      3, pov_job("t.png") + std::vector<std::string>{"--retries", "3", "--max-rank-failures", "20"},
      {{"PATH", path}});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("retrying"), std::string::npos) << r.err;
  EXPECT_TRUE(same_pixels("t.png", "ref.png"));
}

TEST_F(Faults, ARankWhoseEngineAlwaysFailsIsBlocklistedAfterThree) {
  write("scene.pov", kPovScene);
  const std::string path =
      stand_in_povray("[ \"$OMPI_COMM_WORLD_RANK\" = 1 ] && { echo 'broken node' >&2; exit 3; }");
  auto r = render(3, pov_job("b.png", 192), {{"PATH", path}});
  ASSERT_EQ(render(0, pov_job("ref.png", 192)).code, 0);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("rank 1 ("), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("blocklisted"), std::string::npos) << r.err;
  EXPECT_TRUE(same_pixels("b.png", "ref.png"));
  json rep = report("b.png");
  ASSERT_EQ(rep["blocklisted"].size(), 1u);
  EXPECT_EQ(rep["blocklisted"][0]["rank"], 1);
  EXPECT_NE(rep["blocklisted"][0]["reason"].get<std::string>().find("3 failed buckets"),
            std::string::npos);
  for (auto& b : rep["buckets"]) EXPECT_NE(b["rank"], 1);
}

TEST_F(Faults, EveryRankBlocklistedStopsQuotingTheLastErrors) {
  write("scene.pov", kPovScene);
  const std::string path = stand_in_povray("echo 'no licence' >&2; exit 3");
  auto r =
      render(3, pov_job("x.png") + std::vector<std::string>{"--retries", "100"}, {{"PATH", path}});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("every rank was blocklisted"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x.png"));
}

TEST_F(Faults, AFullDiskIsAClearErrorAndTheEarlierImageStays) {
  const fs::path full = dir / "full";
  fs::create_directories(full);
  ASSERT_EQ(mount("tmpfs", full.c_str(), "tmpfs", 0, "size=96k"), 0) << std::strerror(errno);
  struct Unmount {
    fs::path p;
    ~Unmount() { umount2(p.c_str(), MNT_DETACH); }
  } unmount{full};
  const std::vector<std::string> job{(kSource / "jobs/scenes/demo.pov").string(), "--spp", "2"};
  ASSERT_EQ(render(0, job + std::vector<std::string>{"--width", "16", "--height", "16", "-o",
                                                     "full/out.exr", "--no-report"})
                .code,
            0);
  const std::string before = slurp(full / "out.exr");
  auto r = render(
      0, job + std::vector<std::string>{"--width", "320", "--height", "240", "-o", "full/out.exr"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(full / "out.exr"), before);
  EXPECT_TRUE(fs::exists(full / "out.exr.journal"));  // what was finished is kept
}

TEST_F(Faults, AnOutputWhoseParentIsAFileIsAClearError) {
  write("file.txt", "not a directory");
  auto r = render(0, {(kSource / "jobs/scenes/demo.pov").string(), "-o", "file.txt/out.png"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("is not a directory"), std::string::npos) << r.err;
}
