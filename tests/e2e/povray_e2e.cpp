// End-to-end with the real POV-Ray: merged frames against one full render, animations,
// untrusted scenes, failures.
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>

using namespace e2e;
using nlohmann::json;

namespace {

const char* kScene = R"(#include "colors.inc"
camera { location <0, 2, -6> look_at <0, 0.6, 0> angle 50 }
light_source { <4, 6, -5> color White }
light_source { <-5, 3, -2> color rgb 0.4 }
plane { y, 0 pigment { checker color rgb 0.9 color rgb 0.2 scale 0.7 } finish { reflection 0.1 } }
sphere { <-1.3, 0.8, 0> 0.8 pigment { Red } finish { phong 0.8 } }
sphere { <0.6, 0.6, 0.8> 0.6 pigment { color rgbf <0.9, 1, 0.9, 0.8> } interior { ior 1.5 } }
box { <0.9, 0, -1.2> <2.0, 1.1, -0.1> rotate y*25 pigment { color rgb <0.2, 0.4, 1> } }
)";

struct Povray : DispatcherTest {
  void SetUp() override {
    DispatcherTest::SetUp();
    write("scene.pov", kScene);
  }
  // The image one povray process writes for the whole frame.
  void reference(const std::string& out, const std::vector<std::string>& options) {
    auto r = run(std::vector<std::string>{"povray", "-D", "-V", "+Iscene.pov", "+O" + out, "+W96",
                                          "+H64", "+L/usr/share/povray-3.7/include"} +
                     options,
                 dir, {{"POVINI", (dir / "none.ini").string()}});
    ASSERT_EQ(r.code, 0) << r.err;
  }
  std::vector<std::string> job(const std::string& out) {
    return {"scene.pov", "--engine", "povray", "-o", out, "--width", "96", "--height", "64"};
  }
  bool same_pixels(const std::string& a, const std::string& b) {
    Image x = read_image(dir / a), y = read_image(dir / b);
    return x.ok() && x.width == y.width && x.height == y.height && x.channels == y.channels &&
           x.pixels == y.pixels;
  }
};

}  // namespace

TEST_F(Povray, MergedFrameIsBitIdenticalToOneFullRender) {
  write("none.ini", "");
  reference("aa8.png", {"+FN8", "+A0.3", "+AM1", "+R3", "+J", "+Q9"});
  reference("aa16.png", {"+FN16", "+A0.3", "+AM1", "+R3", "+J", "+Q9"});
  reference("noaa16.png", {"+FN16", "-A", "+Q9"});
  struct Case {
    std::string size, depth, aa, ref;
  };
  std::vector<Case> cases{{"16", "8", "0.3", "aa8.png"},    {"32", "8", "0.3", "aa8.png"},
                          {"48", "8", "0.3", "aa8.png"},    {"100", "8", "0.3", "aa8.png"},
                          {"48", "16", "0.3", "aa16.png"},  {"16", "16", "off", "noaa16.png"},
                          {"37", "16", "off", "noaa16.png"}};
  for (auto& c : cases) {
    std::string out = "m" + c.size + "_" + c.depth + "_" + c.aa + ".png";
    auto r = render(
        3, job(out) + std::vector<std::string>{"--bucket-size", c.size, "--bit-depth", c.depth,
                                               "--set", "povray.antialias=" + c.aa});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(same_pixels(out, c.ref)) << out << " differs from " << c.ref;
    json rep = json::parse(slurp(dir / (out + ".report.json")));
    int tile = rep["job"]["tile_size"];
    if (c.aa != "off") {
      EXPECT_EQ(tile % 32, 0) << "tiles snap to POV-Ray's 32 px blocks";
      if (c.size == "48") {
        EXPECT_NE(r.err.find("tiles of 64 px"), std::string::npos) << r.err;
      }
    } else {
      EXPECT_EQ(tile, std::stoi(c.size));
    }
  }
}

TEST_F(Povray, AnimationMatchesPovraysOwnAnimation) {
  write("anim.pov",
        std::string(kScene) + "sphere { <-2 + 4 * clock, 2, 1> 0.3 pigment { Yellow } }\n");
  write("none.ini", "");
  auto r = run({"povray", "-D", "-V", "+Ianim.pov", "+Oown.png", "+W96", "+H64", "+KFI1", "+KFF3",
                "-A", "+L/usr/share/povray-3.7/include"},
               dir, {{"POVINI", (dir / "none.ini").string()}});
  ASSERT_EQ(r.code, 0) << r.err;
  r = render(3, {"anim.pov", "--engine", "povray", "-o", "ours_#.png", "--width", "96", "--height",
                 "64", "--frames", "1-3", "--bucket-size", "50"});
  ASSERT_EQ(r.code, 0) << r.err;
  for (int f = 1; f <= 3; ++f)
    EXPECT_TRUE(
        same_pixels("ours_" + std::to_string(f) + ".png", "own" + std::to_string(f) + ".png"))
        << "frame " << f;
  EXPECT_FALSE(same_pixels("ours_1.png", "ours_3.png")) << "the clock moved nothing";
}

TEST_F(Povray, ParseErrorStopsTheJobWithPovraysMessage) {
  write("broken.pov",
        "camera { location <0,0,-3> look_at 0 }\n\nsphere { 0, 1 pigment { colr Red } }\n");
  auto r = render(3, {"broken.pov", "--engine", "povray", "-o", "b.png"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("broken.pov' line 3"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("retrying"), std::string::npos) << "a parse error is not retried";
  EXPECT_FALSE(fs::exists(dir / "b.png"));
}

TEST_F(Povray, UntrustedScenesCannotReadOrWriteOutside) {
  fs::path outside = dir / "outside" / "written.txt";
  fs::create_directories(outside.parent_path());
  write("writer/w.pov",
        "#fopen F \"" + outside.string() + "\" write\n#write (F, \"x\")\n#fclose F\n" + kScene);
  write("reader/r.pov", std::string("#fopen F \"/etc/passwd\" read\n#read (F, S)\n") + kScene);
  auto w = render(0, {"writer/w.pov", "--engine", "povray", "-o", "w.png"});
  EXPECT_NE(w.code, 0);
  EXPECT_NE(w.err.find("Cannot open user file"), std::string::npos) << w.err;
  EXPECT_FALSE(fs::exists(outside));
  auto r = render(0, {"reader/r.pov", "--engine", "povray", "-o", "r.png"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("r.pov' line 1"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "w.png"));
  EXPECT_FALSE(fs::exists(dir / "r.png"));
}

// A stand-in povray on PATH that fails the first attempt at every region starting at column 1
// and then behaves: the image must still be right, with the retries in the report.
TEST_F(Povray, FailingBucketsAreRetriedAndTheImageIsStillRight) {
  write("none.ini", "");
  reference("ref.png", {"+FN8", "-A", "+Q9"});
  write("bin/povray",
        "#!/bin/sh\n"
        "for a in \"$@\"; do case $a in +SR*) row=${a#+SR};; +SC1) first=1;; esac; done\n"
        "m=" +
            (dir / "failed_").string() +
            "$row\n"
            "if [ -n \"$first\" ] && [ ! -e $m ]; then touch $m; exit 2; fi\n"
            "exec /usr/bin/povray \"$@\"\n");
  chmod((dir / "bin/povray").c_str(), 0755);
  std::string path = (dir / "bin").string() + ":" + std::getenv("PATH");
  auto r = render(3,
                  job("f.png") + std::vector<std::string>{"--bucket-size", "32", "--set",
                                                          "povray.sandbox=false"},
                  {{"PATH", path}});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("retrying"), std::string::npos) << r.err;
  EXPECT_TRUE(same_pixels("f.png", "ref.png"));
  json rep = json::parse(slurp(dir / "f.png.report.json"));
  int retried = 0;
  for (auto& b : rep["buckets"]) retried += b["attempts"].get<int>() > 1;
  EXPECT_EQ(retried, 2) << "one per tile row";
}

TEST_F(Povray, HungEngineIsKilledAtTheTimeoutAndTheJobStopsNamingTheBucket) {
  // It would hang for ten minutes: a job that ends within three was not waiting for it, even
  // on a loaded machine or under the sanitizers.
  write("bin/povray", "#!/bin/sh\nsleep 600\n");
  chmod((dir / "bin/povray").c_str(), 0755);
  std::string path = (dir / "bin").string() + ":" + std::getenv("PATH");
  auto t0 = std::chrono::steady_clock::now();
  auto r =
      render(2,
             job("h.png") + std::vector<std::string>{"--bucket-size", "100", "--set",
                                                     "povray.sandbox=false", "--bucket-timeout",
                                                     "1", "--retries", "1"},
             {{"PATH", path}});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("bucket_timeout"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bucket 0"), std::string::npos) << r.err;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(180));
  EXPECT_FALSE(fs::exists(dir / "h.png"));
}

TEST_F(Povray, RefusesWhatItCannotDo) {
  auto r = render(0, job("s.png") + std::vector<std::string>{"--bucket", "samples"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("cannot render sample ranges"), std::string::npos) << r.err;
  r = render(0, job("s.png") + std::vector<std::string>{"--set", "povray.options=+O/tmp/x.png"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("+O/tmp/x.png"), std::string::npos) << r.err;
  r = render(0, job("s.png"), {{"PATH", "/nonexistent"}});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("povray program is not on PATH"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "s.png"));
}

namespace {

// 8-bit values of an image; empty when it cannot be read.
std::vector<int> values8(const fs::path& png) {
  Image img = read_image(png);
  std::vector<int> v;
  for (float f : img.pixels) v.push_back(int(f * 255.0f + 0.5f));
  return v;
}

// The mean absolute step between neighbouring pixels (RGB, 8-bit), across the edges of
// `tile`-pixel tiles (`across`) or everywhere else. A frame with seams steps more across the
// edges than the frame it is compared with.
double mean_step(const std::vector<int>& v, int w, int h, int tile, bool across) {
  double sum = 0;
  long n = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        const int here = v[(size_t(y) * w + x) * 3 + c];
        if (x > 0 && (x % tile == 0) == across)
          sum += std::abs(here - v[(size_t(y) * w + x - 1) * 3 + c]), ++n;
        if (y > 0 && (y % tile == 0) == across)
          sum += std::abs(here - v[(size_t(y - 1) * w + x) * 3 + c]), ++n;
      }
  return n ? sum / n : 0;
}

double mean_difference(const std::vector<int>& a, const std::vector<int>& b) {
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) sum += std::abs(a[i] - b[i]);
  return a.empty() ? 0 : sum / a.size();
}

}  // namespace

// A scene with radiosity from POV-Ray's examples: every bucket loads one cache of the whole
// frame's pretrace, so the seams of separate pretraces are gone (each bucket still adds samples
// of its own, so the frame is not bit-identical to one render: measured bounds below).
TEST_F(Povray, RadiosityIsSharedAcrossBucketsWithoutSeams) {
  const fs::path scene = "/usr/share/doc/povray/examples/radiosity/radiosity2.pov";
  ASSERT_TRUE(fs::exists(scene)) << "povray-examples is not installed";
  write("none.ini", "");
  const int W = 128, H = 96, tile = 32;
  auto povray = [&](std::vector<std::string> options) {
    auto r =
        run(std::vector<std::string>{"povray", "-D", "-V", "+I" + scene.string(), "+W128", "+H96",
                                     "+FN8", "+Q9", "+WT1", "+L" + scene.parent_path().string(),
                                     "+L/usr/share/povray-3.7/include"} +
                options,
            dir, {{"POVINI", (dir / "none.ini").string()}});
    ASSERT_EQ(r.code, 0) << r.err;
  };
  povray({"-A", "+Oown.png"});
  // The cache as the engine builds it, and one render of the whole frame from it.
  povray({"-A", "+RFO", "+RF" + (dir / "frame.rca").string(), "+Opre.png"});
  povray({"-A", "+RFI", "+RF" + (dir / "frame.rca").string(), "+Oone_cache.png"});
  for (std::string share : {"true", "false"}) {
    auto r = render(3, {scene.string(), "--engine", "povray", "-o", share + ".png", "--width",
                        "128", "--height", "96", "--bucket-size", "32", "--threads", "1", "--set",
                        "povray.share_radiosity=" + share});
    ASSERT_EQ(r.code, 0) << r.err;
    json rep = json::parse(slurp(dir / (share + ".png.report.json")));
    const std::string notes = rep["notes"].dump(), features = rep["features"].dump();
    if (share == "true") {
      EXPECT_NE(features.find("radiosity_shared"), std::string::npos) << features;
      EXPECT_NE(notes.find("one pretrace of the whole frame"), std::string::npos) << notes;
    } else {
      EXPECT_NE(features.find("radiosity_per_bucket"), std::string::npos) << features;
      EXPECT_NE(notes.find("not shared, povray.share_radiosity is off"), std::string::npos)
          << notes;
    }
  }
  const auto own = values8(dir / "own.png"), one_cache = values8(dir / "one_cache.png");
  const auto shared = values8(dir / "true.png"), apart = values8(dir / "false.png");
  ASSERT_EQ(shared.size(), size_t(W * H * 3));
  ASSERT_EQ(apart.size(), shared.size());
  const double own_edges = mean_step(own, W, H, tile, true);
  const double seams_shared = mean_step(shared, W, H, tile, true) - own_edges;
  const double seams_apart = mean_step(apart, W, H, tile, true) - own_edges;
  const double off_shared = mean_difference(shared, one_cache),
               off_apart = mean_difference(apart, own);
  std::printf(
      "step across tile edges over povray's own: shared %+.3f, per bucket %+.3f; mean "
      "difference: shared to the one-cache render %.3f/255, per bucket to povray %.3f/255\n",
      seams_shared, seams_apart, off_shared, off_apart);
  EXPECT_LT(seams_shared, 0.3) << "the shared cache leaves no seams";
  EXPECT_LT(seams_shared, seams_apart) << "separate pretraces step at the tile edges";
  EXPECT_LT(off_shared, 1.0);
  EXPECT_LT(off_shared, off_apart);
}
