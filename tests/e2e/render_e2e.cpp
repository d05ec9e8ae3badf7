// End-to-end: the real dispatcher binary, alone and under the real mpirun.
#include "dispatcher/run/report.h"
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <set>

using namespace e2e;
using nlohmann::json;

namespace {

const fs::path kScene = kSource / "jobs/scenes/demo.pov";

struct Render : DispatcherTest {
  std::vector<std::string> small(const std::string& out, int spp = 4) {
    return {kScene.string(), "-o", out,     "--width",          "64",
            "--height",      "48", "--spp", std::to_string(spp)};
  }
};

}  // namespace

TEST_F(Render, BitIdenticalAcrossRankCountsTileSizesAndThreads) {
  struct Case {
    int np;
    std::string tile, threads;
  };
  std::vector<Case> cases{{0, "32", "1"}, {1, "16", "2"}, {2, "37", "1"},
                          {4, "16", "1"}, {4, "32", "1"}, {3, "37", "2"}};
  Image first;
  for (auto& c : cases) {
    std::string out = "np" + std::to_string(c.np) + "_" + c.tile + "_" + c.threads + ".exr";
    auto r = render(c.np, small(out) + std::vector<std::string>{"--bucket-size", c.tile,
                                                                "--threads", c.threads});
    ASSERT_EQ(r.code, 0) << r.err;
    Image img = read_image(dir / out);
    ASSERT_TRUE(img.ok()) << out;
    ASSERT_EQ(img.width, 64);
    if (!first.ok()) {
      first = img;
      double sum = 0;
      for (float v : img.pixels) sum += v;
      EXPECT_GT(sum, 0) << "the image is black";
      continue;
    }
    EXPECT_TRUE(img.pixels == first.pixels) << out << " differs from the first render";
  }
}

TEST_F(Render, SampleRangesAgreeWithTiles) {
  ASSERT_EQ(render(3, small("tiles.exr", 12)).code, 0);
  auto r = render(3, small("samples.exr", 12) +
                         std::vector<std::string>{"--bucket", "samples", "--bucket-size", "5"});
  ASSERT_EQ(r.code, 0) << r.err;
  Image a = read_image(dir / "tiles.exr"), b = read_image(dir / "samples.exr");
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  double worst = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i)
    worst = std::max(worst, std::abs(double(a.pixels[i]) - b.pixels[i]) /
                                std::max(1e-3, std::abs(double(a.pixels[i]))));
  EXPECT_LE(worst, 1e-5);
}

TEST_F(Render, ReportAndMapsSayWhoRenderedWhat) {
  auto r = render(3, small("f.png") + std::vector<std::string>{"--bucket-size", "16"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("image: "), std::string::npos);
  EXPECT_NE(r.out.find("f.png.report.json"), std::string::npos);
  EXPECT_NE(r.err.find("buckets 12/12 (100%)"), std::string::npos) << r.err;
  json rep = json::parse(slurp(dir / "f.png.report.json"));
  EXPECT_EQ(rep["ranks"], 3);
  EXPECT_EQ(rep["job"]["tile_size"], 16);
  ASSERT_EQ(rep["buckets"].size(), 12u);
  std::set<int> ranks;
  for (auto& b : rep["buckets"]) {
    ranks.insert(b["rank"].get<int>());
    EXPECT_GE(b["attempts"].get<int>(), 1);
    EXPECT_GE(b["end"].get<double>(), b["start"].get<double>());
  }
  for (int rank : ranks) EXPECT_TRUE(rank == 1 || rank == 2) << rank;
  ASSERT_EQ(rep["workers"].size(), 2u);
  for (auto& w : rep["workers"]) EXPECT_EQ(w["engine_starts"], 1);
  EXPECT_GT(rep["wall_seconds"].get<double>(), 0);

  Image cx = read_image(dir / "f.png.complexity.png");
  EXPECT_EQ(cx.width, 64);
  EXPECT_EQ(cx.height, 48);
  Image nodes = read_image(dir / "f.png.nodes.png");
  ASSERT_EQ(nodes.width, 64);
  EXPECT_GT(nodes.height, 48);  // the legend below
  // Each bucket's centre pixel has its rank's colour.
  for (auto& b : rep["buckets"]) {
    auto rect = b["rect"];
    int x = (rect[0].get<int>() + rect[2].get<int>()) / 2,
        y = (rect[1].get<int>() + rect[3].get<int>()) / 2;
    float want[3];
    dispatcher::rank_colour(b["rank"], want);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(nodes.pixels[(size_t(y) * nodes.width + x) * nodes.channels + c], want[c], 0.01);
  }
}

TEST_F(Render, FramesFollowTheOutputPattern) {
  auto r = render(3, small("anim_##.png") +
                         std::vector<std::string>{"--frames", "2-3,7", "--bucket", "frames"});
  ASSERT_EQ(r.code, 0) << r.err;
  for (auto f : {"anim_02.png", "anim_03.png", "anim_07.png"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_TRUE(fs::exists(dir / "anim_02-07.png.report.json"));
  json rep = json::parse(slurp(dir / "anim_02-07.png.report.json"));
  EXPECT_EQ(rep["buckets"].size(), 3u);
}

TEST_F(Render, JobFileRendersWithPathsRelativeToIt) {
  fs::create_directories(dir / "jobs");
  fs::copy(kScene, dir / "jobs" / "scene.pov");
  std::ofstream(dir / "jobs" / "j.toml") << "scene = \"scene.pov\"\noutput = \"../o/j.png\"\n"
                                            "width = 40\nheight = 30\nspp = 2\n";
  auto r = render(2, {(dir / "jobs" / "j.toml").string(), "--no-report"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "o" / "j.png"));
  EXPECT_FALSE(fs::exists(dir / "o" / "j.png.report.json"));
}

TEST_F(Render, HelpDocumentsEveryKey) {
  auto r = run({kBinary.string(), "render", "--help"}, dir);
  ASSERT_EQ(r.code, 0);
  for (auto key : {"--engine", "--output", "--width", "--height", "--frames", "--bucket",
                   "--bucket-size", "--spp", "--seed", "--prefetch", "--threads", "--report",
                   "--bit-depth", "--set", "[builtin]", "max_depth"})
    EXPECT_NE(r.out.find(key), std::string::npos) << key;
}

// Every bad input: a clear message naming what and where, a non-zero exit, and no output file
// made or overwritten.
TEST_F(Render, BadInputsFailClearlyAndTouchNothing) {
  std::ofstream(dir / "keep.png") << "an earlier good image";
  std::ofstream(dir / "bad.pov") << "camera { location <0,0,-3> look_at 0 }\n"
                                    "sphere { 0, 1 pigment { color rgb 1 } }\n"
                                    "parametric { }\n";
  std::ofstream(dir / "syntax.pov") << "sphere { <0,0,0>, 1 pigment { color rgb 1 }\n";
  std::ofstream(dir / "k.toml") << "scene = \"bad.pov\"\nbucketsize = 3\n";
  std::ofstream(dir / "t.toml") << "scene = \"" << kScene.string() << "\"\n\nwidth = \"wide\"\n";
  struct Case {
    std::vector<std::string> args;
    std::vector<std::string> says;
  };
  std::string s = kScene.string();
  std::vector<Case> cases{
      {{"k.toml", "-o", "keep.png"}, {"k.toml:2:", "unknown key 'bucketsize'", "bucket_size"}},
      {{"t.toml", "-o", "keep.png"}, {"t.toml:3:", "'width'", "positive integer"}},
      {{s, "-o", "keep.png", "--bucket-size", "0"}, {"--bucket-size", "got '0'"}},
      {{s, "-o", "keep.png", "--frames", "5-2"}, {"--frames", "5-2", "backwards"}},
      {{s, "-o", "keep.png", "--engine", "cycles"}, {"'cycles'", "builtin"}},
      {{s, "-o", "keep.png", "--set", "builtin.max_depth=-1"}, {"max_depth", "-1"}},
      {{"missing.pov", "-o", "keep.png"}, {"missing.pov", "no such file"}},
      {{"bad.pov", "-o", "keep.png"}, {"bad.pov:3:1", "parametric", "--engine povray"}},
      {{"syntax.pov", "-o", "keep.png"}, {"syntax.pov:"}},
      {{s, "-o", "image.jpq"}, {"image.jpq", "extension"}},
      {{s, "-o", "keep.png/x.png"}, {"not a directory"}},
  };
  for (auto& c : cases)
    for (int np : {0, 2}) {
      if (np == 2 && &c != &cases[0] && &c != &cases[7]) continue;  // two cases under mpirun
      auto r = render(np, c.args);
      std::string cmd;
      for (auto& a : c.args) cmd += a + " ";
      EXPECT_NE(r.code, 0) << cmd;
      for (auto& want : c.says)
        EXPECT_NE(r.err.find(want), std::string::npos) << cmd << ": " << r.err;
      EXPECT_TRUE(slurp(dir / "keep.png") == "an earlier good image") << cmd << " overwrote it";
      EXPECT_FALSE(fs::exists(dir / "image.jpq"));
      EXPECT_FALSE(fs::exists(dir / "keep.png.report.json"));
    }
  for (auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos) << e.path();
}

// OpenImageIO (271 shared libraries) is in a module that rank 0 loads when the job needs it
// (here a TIFF frame); the worker ranks read the engines' images with libpng and OpenEXR, and
// an RGB PNG and the report are written with libpng and FreeType: then no rank loads it. The
// loader's own log says who loaded what.
TEST_F(Render, OnlyRankZeroLoadsOpenImageIOAndOnlyWhenTheJobNeedsIt) {
  struct Case {
    std::string out;
    std::vector<std::string> more;
    int loading;
  };
  for (const Case& c : {Case{"out.tif", {"--no-report"}, 1}, Case{"out.png", {}, 0},
                        Case{"out.png", {"--no-report"}, 0}}) {
    const fs::path logs = dir / "loader";
    fs::remove_all(logs);
    fs::create_directories(logs);
    auto r = render(3, small(c.out) + c.more,
                    {{"LD_DEBUG", "files"}, {"LD_DEBUG_OUTPUT", (logs / "ld").string()}});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(fs::exists(dir / c.out));
    if (c.more.empty()) EXPECT_TRUE(fs::exists(dir / (c.out + ".report.html")));
    int dispatchers = 0, loading = 0;
    for (const auto& e : fs::directory_iterator(logs)) {
      const std::string log = slurp(e.path());
      if (log.find("initialize program: " + kBinary.string()) == std::string::npos)
        continue;  // mpirun and its daemon
      ++dispatchers;
      const bool module = log.find("dispatcher_oiio.so") != std::string::npos;
      EXPECT_EQ(module, log.find("libOpenImageIO.so") != std::string::npos) << e.path();
      loading += module;
    }
    EXPECT_EQ(dispatchers, 3);
    EXPECT_EQ(loading, c.loading) << c.out << (c.more.empty() ? "" : " " + c.more[0]);
  }
}

// A binary without its module (copied alone) says what is missing when the job needs the module,
// and no rank waits forever.
TEST_F(Render, AMissingOpenImageIOModuleIsNamedAndStopsEveryRank) {
  const fs::path alone = dir / "bin" / "dispatcher";
  fs::create_directories(alone.parent_path());
  fs::copy_file(kBinary, alone);
  auto r =
      run(mpirun(2) + std::vector<std::string>{alone.string(), "render"} + small("out.tif"), dir);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(
      r.err.find("dispatcher_oiio.so is not installed (looked at " + alone.parent_path().string()),
      std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "out.tif"));
  // A job that needs nothing of it (an RGB PNG and its report) renders without it.
  r = run(mpirun(2) + std::vector<std::string>{alone.string(), "render"} + small("out.png"), dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "out.png"));
  EXPECT_TRUE(fs::exists(dir / "out.png.report.html"));
}
