#include "adapters/process/process.h"

#include "adapters/engine.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>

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
