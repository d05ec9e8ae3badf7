#include "dispatcher/run/job.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace dispatcher;
namespace fs = std::filesystem;

namespace {
struct JobFiles : ::testing::Test {
  fs::path dir;
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("job_test_" + std::to_string(getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir / "scenes");
    std::ofstream(dir / "scenes" / "s.pov") << "sphere { 0, 1 pigment { color rgb 1 } }\n";
  }
  void TearDown() override { fs::remove_all(dir); }
  fs::path write(const std::string& text) {
    std::ofstream(dir / "job.toml") << text;
    return dir / "job.toml";
  }
  // The message of the Error that loading throws.
  std::string error_of(const std::string& text, std::vector<Setting> cli = {}) {
    try {
      load_job(write(text), cli);
    } catch (const Error& e) {
      return e.what();
    }
    return "(no error)";
  }
};
}  // namespace

TEST_F(JobFiles, ReadsEveryKeyRelativeToTheJobFile) {
  auto job = load_job(write("scene = \"scenes/s.pov\"\noutput = \"out/f_##.exr\"\nwidth = 64\n"
                            "height = 32\nframes = \"1-3\"\nbucket = \"samples\"\nbucket_size = 4\n"
                            "spp = 12\nseed = 9\nprefetch = 3\nthreads = 2\nbit_depth = 16\n"
                            "report = false\n[builtin]\nmax_depth = 3\n"),
                      {});
  EXPECT_EQ(job.scene, dir / "scenes/s.pov");
  EXPECT_EQ(job.engine, "builtin");
  EXPECT_EQ(job.width, 64);
  EXPECT_EQ(job.frames, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(job.bucket, BucketKind::Samples);
  EXPECT_EQ(job.effective_bucket_size(), 4);
  EXPECT_EQ(job.seed, 9u);
  EXPECT_EQ(job.prefetch, 3);
  EXPECT_EQ(job.bit_depth, 16);
  EXPECT_FALSE(job.report);
  EXPECT_EQ(job.engine_options.get_int("max_depth"), 3);
  EXPECT_EQ(job.output_for_frame(2), dir / "out/f_02.exr");
  EXPECT_EQ(job.report_base(), dir / "out/f_01-03.exr");
}

TEST_F(JobFiles, CommandLineWins) {
  auto job = load_job(write("scene = \"scenes/s.pov\"\nwidth = 64\n"),
                      {{"width", "100", "command line (--width)"},
                       {"builtin.max_depth", "5", "command line (--set builtin.max_depth=5)"}});
  EXPECT_EQ(job.width, 100);
  EXPECT_EQ(job.engine_options.get_int("max_depth"), 5);
}

TEST_F(JobFiles, UnknownKeyNamesFileLineAndSuggests) {
  auto e = error_of("scene = \"scenes/s.pov\"\n\nbucketsize = 3\n");
  EXPECT_NE(e.find("job.toml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'bucketsize'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'bucket_size'"), std::string::npos) << e;
}

TEST_F(JobFiles, WrongTypeAndImpossibleValues) {
  auto e = error_of("scene = \"scenes/s.pov\"\nwidth = \"wide\"\n");
  EXPECT_NE(e.find("job.toml:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("'width'"), std::string::npos) << e;
  EXPECT_NE(e.find("positive integer"), std::string::npos) << e;
  e = error_of("scene = \"scenes/s.pov\"\nbucket_size = 0\n");
  EXPECT_NE(e.find("job.toml:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("got 0"), std::string::npos) << e;
  e = error_of("scene = \"scenes/s.pov\"\nframes = \"5-2\"\n");
  EXPECT_NE(e.find("job.toml:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("backwards"), std::string::npos) << e;
  e = error_of("scene = \"scenes/s.pov\"\nbucket = \"squares\"\n");
  EXPECT_NE(e.find("tiles, samples or frames"), std::string::npos) << e;
  e = error_of("scene = \"scenes/s.pov\"\n[builtin]\nmax_depth = 0\n");
  EXPECT_NE(e.find("job.toml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("max_depth"), std::string::npos) << e;
  e = error_of("scene = \"scenes/s.pov\"\n[builtin]\nmax_dept = 2\n");
  EXPECT_NE(e.find("did you mean 'max_depth'"), std::string::npos) << e;
  e = error_of("scene = \"scenes/s.pov\"\n[builtn]\nmax_depth = 2\n");
  EXPECT_NE(e.find("[builtn]"), std::string::npos) << e;
}

TEST_F(JobFiles, CommandLineErrorsSayWhichOption) {
  auto e = error_of("scene = \"scenes/s.pov\"\n", {{"spp", "lots", "command line (--spp)"}});
  EXPECT_NE(e.find("command line (--spp)"), std::string::npos) << e;
  EXPECT_NE(e.find("'lots'"), std::string::npos) << e;
}

TEST_F(JobFiles, SyntaxErrorNamesTheLine) {
  auto e = error_of("scene = \"scenes/s.pov\"\nwidth = = 3\n");
  EXPECT_NE(e.find("job.toml:2:"), std::string::npos) << e;
}

TEST_F(JobFiles, MissingSceneAndUnknownEngine) {
  EXPECT_NE(error_of("width = 3\n").find("'scene' is missing"), std::string::npos);
  EXPECT_NE(error_of("scene = \"nope.pov\"\n").find("no such scene"), std::string::npos);
  auto e = error_of("scene = \"scenes/s.pov\"\nengine = \"bulitin\"\n");
  EXPECT_NE(e.find("job.toml:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'builtin'"), std::string::npos) << e;
}

TEST_F(JobFiles, SceneGivenDirectlyTakesTheEngineFromItsExtension) {
  auto job = load_job(dir / "scenes" / "s.pov", {});
  EXPECT_EQ(job.engine, "builtin");
  EXPECT_EQ(job.output.filename(), "s.png");
}

TEST_F(JobFiles, SeveralFramesWithoutAPatternGetOne) {
  auto job =
      load_job(dir / "scenes" / "s.pov", {{"frames", "1,5", "cli"}, {"output", "a.png", "cli"}});
  EXPECT_EQ(job.output_for_frame(5).filename(), "a_0005.png");
}

TEST(Frames, Lists) {
  EXPECT_EQ(parse_frames("1", "x"), std::vector<int>{1});
  EXPECT_EQ(parse_frames("1,5,9-12", "x"), (std::vector<int>{1, 5, 9, 10, 11, 12}));
  EXPECT_THROW(parse_frames("5-2", "x"), Error);
  EXPECT_THROW(parse_frames("", "x"), Error);
  EXPECT_THROW(parse_frames("a-b", "x"), Error);
  EXPECT_THROW(parse_frames("1,1", "x"), Error);
  EXPECT_THROW(parse_frames("-3", "x"), Error);
}

// A canary: values lowered while testing must not ship.
TEST_F(JobFiles, FaultHandlingDefaultsArePinned) {
  Job job = load_job(dir / "scenes" / "s.pov", {});
  EXPECT_EQ(job.retries, 2);
  EXPECT_EQ(job.bucket_timeout, 0);
  EXPECT_EQ(job.rank_timeout, 60);
  EXPECT_EQ(job.max_rank_failures, 3);
  EXPECT_TRUE(job.journal);
  EXPECT_FALSE(job.resume);
  EXPECT_FALSE(job.fresh);
}

TEST_F(JobFiles, RemembersWhereEachKeyWasSet) {
  auto job = load_job(write("scene = \"scenes/s.pov\"\nwidth = 64\n"),
                      {{"spp", "4", "command line (--spp)"}});
  EXPECT_TRUE(job.is_set("width"));
  EXPECT_TRUE(job.is_set("spp"));
  EXPECT_FALSE(job.is_set("height"));
  EXPECT_EQ(job.origin_of("width"), "job.toml:2:9");
  EXPECT_EQ(job.origin_of("spp"), "command line (--spp)");
  EXPECT_EQ(job.origin_of("height"), "default");
}

TEST_F(JobFiles, ServeTakesAPortOrAnAddressAndAPort) {
  auto job = load_job(write("scene = \"scenes/s.pov\"\nserve = 8080\n"), {});
  EXPECT_EQ(job.serve_host, "127.0.0.1");  // never reachable from elsewhere unless asked
  EXPECT_EQ(job.serve_port, 8080);
  EXPECT_EQ(load_job(write("scene = \"scenes/s.pov\"\n"), {}).serve_port, -1);  // off
  job = load_job(write("scene = \"scenes/s.pov\"\n"),
                 {{"serve", "0.0.0.0:0", "command line (--serve)"}});
  EXPECT_EQ(job.serve_host, "0.0.0.0");
  EXPECT_EQ(job.serve_port, 0);
  EXPECT_EQ(parse_serve_address("[::1]:9000", "x"), std::make_pair(std::string("::1"), 9000));
  const std::string bad = error_of("scene = \"scenes/s.pov\"\nserve = \"localhost:80a\"\n");
  EXPECT_NE(bad.find("job.toml:2:9: key 'serve': 'localhost:80a': '80a' is not a port"),
            std::string::npos)
      << bad;
  EXPECT_NE(error_of("scene = \"scenes/s.pov\"\n", {{"serve", ":80", "command line (--serve)"}})
                .find("command line (--serve): key 'serve': ':80': no address before the ':'"),
            std::string::npos);
  EXPECT_NE(
      error_of("scene = \"scenes/s.pov\"\nserve = 70000\n").find("is not a port (0 to 65535)"),
      std::string::npos);
}

TEST_F(JobFiles, EngineMemoryLimitTakesBytesWithSuffixes) {
  EXPECT_EQ(load_job(dir / "scenes" / "s.pov", {}).engine_memory_limit, 0u);  // no limit
  auto job = load_job(write("scene = \"scenes/s.pov\"\nengine_memory_limit = \"2G\"\n"), {});
  EXPECT_EQ(job.engine_memory_limit, std::uint64_t(2) << 30);
  job = load_job(write("scene = \"scenes/s.pov\"\nengine_memory_limit = 1048576\n"), {});
  EXPECT_EQ(job.engine_memory_limit, 1u << 20);
  job = load_job(write("scene = \"scenes/s.pov\"\nengine_memory_limit = \"2G\"\n"),
                 {{"engine_memory_limit", "512M", "command line (--engine-memory-limit)"}});
  EXPECT_EQ(job.engine_memory_limit, 512u << 20);
}

TEST_F(JobFiles, ABadEngineMemoryLimitNamesTheKeyAndTheValue) {
  const std::string toml = error_of("scene = \"scenes/s.pov\"\nengine_memory_limit = \"12X\"\n");
  EXPECT_NE(toml.find("job.toml:2:23: key 'engine_memory_limit'"), std::string::npos) << toml;
  EXPECT_NE(toml.find("got '12X'"), std::string::npos) << toml;
  EXPECT_NE(toml.find("K, M or G suffix"), std::string::npos) << toml;
  EXPECT_NE(error_of("scene = \"scenes/s.pov\"\nengine_memory_limit = -1\n").find("got -1"),
            std::string::npos);
  const std::string cli =
      error_of("scene = \"scenes/s.pov\"\n",
               {{"engine_memory_limit", "lots", "command line (--engine-memory-limit)"}});
  EXPECT_NE(cli.find("command line (--engine-memory-limit): key 'engine_memory_limit'"),
            std::string::npos)
      << cli;
  EXPECT_NE(cli.find("got 'lots'"), std::string::npos) << cli;
}
