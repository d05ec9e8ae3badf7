#include "adapters/process/process.h"

#include "adapters/engine.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

using namespace dispatcher;
namespace fs = std::filesystem;

TEST(Process, RunsAnArgumentVectorWithoutAShell) {
  auto dir = fs::temp_directory_path() / ("process_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  ProcessSpec spec;
  spec.argv = {"echo", "$HOME; rm -rf /", "`x`"};
  spec.stdout_file = dir / "out";
  Process p(spec);
  EXPECT_EQ(p.wait(), 0);
  std::ifstream in(dir / "out");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "$HOME; rm -rf / `x`");
  fs::remove_all(dir);
}

TEST(Process, ReportsExitCodesAndSignals) {
  ProcessSpec spec;
  spec.argv = {"sh", "-c", "exit 3"};
  Process a(spec);
  EXPECT_EQ(a.wait(), 3);
  spec.argv = {"sh", "-c", "kill -9 $$"};
  Process b(spec);
  EXPECT_EQ(b.wait(), 128 + 9);
}

TEST(Process, TimeoutKillsTheWholeGroup) {
  auto dir = fs::temp_directory_path() / ("process_test_g" + std::to_string(getpid()));
  fs::create_directories(dir);
  // The child starts a grandchild that would write a marker after the timeout.
  ProcessSpec spec;
  spec.argv = {"sh", "-c", "(sleep 1; touch " + (dir / "marker").string() + ") & sleep 5"};
  Process p(spec);
  auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(p.wait(0.2).has_value());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));
  EXPECT_FALSE(fs::exists(dir / "marker"));
  fs::remove_all(dir);
}

TEST(Process, MissingProgramIsAClearError) {
  try {
    ProcessSpec spec;
    spec.argv = {"no-such-engine-xyz"};
    Process p(spec);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-engine-xyz"), std::string::npos);
  }
  EXPECT_TRUE(find_on_path("no-such-engine-xyz").empty());
  EXPECT_FALSE(find_on_path("sh").empty());
}

namespace {
// A grandchild (under sh) that holds `mib` MiB resident for up to `seconds`.
ProcessSpec holding(int mib, int seconds) {
  ProcessSpec spec;
  spec.argv = {"sh", "-c",
               "python3 -c 'import time; x = b\"x\" * (" + std::to_string(mib) +
                   " << 20); time.sleep(" + std::to_string(seconds) + ")'; true"};
  return spec;
}
}  // namespace

TEST(Process, AChildTreeOverItsMemoryLimitIsKilledAndSaysSo) {
  ProcessSpec spec = holding(256, 30);
  spec.memory_limit = 64 << 20;
  Process p(spec);
  const auto status = p.wait(25);  // the watch kills it long before
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 128 + 9);
  EXPECT_TRUE(p.out_of_memory());
  const std::string message = p.out_of_memory_message();
  EXPECT_EQ(message.rfind("out of memory (limit 64 MiB): ", 0), 0u) << message;
  EXPECT_NE(message.find("resident when it was killed"), std::string::npos) << message;
}

TEST(Process, AChildUnderItsLimitRunsAndItsPeakIsMeasured) {
  ProcessSpec spec = holding(300, 0);  // more than the other tests' children reach
  spec.memory_limit = 1u << 30;
  Process p(spec);
  EXPECT_EQ(p.wait(25), 0);
  EXPECT_FALSE(p.out_of_memory());
  // Reaped: the largest child's peak (the grandchild's, collected by sh) counts.
  EXPECT_GE(engine_peak_rss_bytes(), std::uint64_t(300) << 20);
}

TEST(Process, AChildsPeakIsItsOwnNotItsParents) {
  // This process first holds 400 MiB, so its own peak (getrusage's ru_maxrss, which a
  // posix_spawn'ed child inherits until its exec) is far above what the child holds.
  {
    std::vector<char> big(std::size_t(400) << 20);
    for (std::size_t i = 0; i < big.size(); i += 4096) big[i] = char(i);
    volatile char sink = big[big.size() / 2];
    (void)sink;
  }
  ProcessSpec spec = holding(40, 1);
  Process p(spec);
  EXPECT_EQ(p.wait(25), 0);
  EXPECT_GE(p.peak_resident_bytes(), std::uint64_t(40) << 20);
  EXPECT_LT(p.peak_resident_bytes(), std::uint64_t(200) << 20);
}

TEST(Process, ALiveChildsPeakIsMeasuredToo) {
  ProcessSpec spec;
  spec.argv = {"python3", "-c",
               "import sys, time; x = b'x' * (160 << 20); print('held', flush=True); "
               "time.sleep(30)"};
  const fs::path out = fs::temp_directory_path() / ("process_test_m" + std::to_string(getpid()));
  spec.stdout_file = out;
  Process p(spec);
  std::string said;
  for (int i = 0; i < 2000 && said.empty() && p.running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::ifstream(out) >> said;
  }
  ASSERT_EQ(said, "held");
  EXPECT_GE(tree_peak_resident_bytes(p.pid()), std::uint64_t(160) << 20);
  EXPECT_GE(engine_peak_rss_bytes(), std::uint64_t(160) << 20);
  EXPECT_GE(tree_resident_bytes(p.pid()), std::uint64_t(160) << 20);
  p.kill();
  fs::remove(out);
}
