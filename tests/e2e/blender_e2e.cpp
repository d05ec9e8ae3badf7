// End-to-end with the real Blender: the dispatcher binary under the real mpirun against
// Blender's own renders of the same .blend, which the tests generate with make_scene.py.
#include "dispatcher/run/film.h"
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <random>

using namespace e2e;
using nlohmann::json;

namespace {

const fs::path kMakeScene = kSource / "jobs/blender/make_scene.py";

// Pixel for pixel, over the channels both images have.
::testing::AssertionResult same_pixels(const Image& a, const Image& b, double tolerance = 0) {
  if (!a.ok() || !b.ok()) return ::testing::AssertionFailure() << "an image is missing";
  if (a.width != b.width || a.height != b.height)
    return ::testing::AssertionFailure() << "sizes differ";
  const int channels = std::min(a.channels, b.channels);
  long long differ = 0;
  double worst = 0;
  for (size_t p = 0; p < size_t(a.width) * a.height; ++p)
    for (int c = 0; c < channels; ++c) {
      double x = a.pixels[p * a.channels + c], y = b.pixels[p * b.channels + c];
      double d = std::abs(x - y) / std::max(1.0, std::abs(y));
      if (d > tolerance || (tolerance == 0 && x != y)) ++differ;
      worst = std::max(worst, d);
    }
  if (differ)
    return ::testing::AssertionFailure() << differ << " values differ, worst by " << worst;
  return ::testing::AssertionSuccess();
}

class BlenderEndToEnd : public ::testing::Test {
protected:
  // One scene for the suite, 64x48, 16 samples, frames 1-3 with a moving cube, 32-bit float EXR,
  // and Blender's own renders of it: each made on first use (ctest runs every test in a process
  // of its own, so a test pays only for what it compares against).
  static fs::path suite;
  static void SetUpTestSuite() {
    suite = fs::temp_directory_path() / ("blender_e2e_" + std::to_string(getpid()));
    fs::remove_all(suite);
    fs::create_directories(suite);
  }
  static void TearDownTestSuite() {
    if (!::testing::UnitTest::GetInstance()->Failed()) fs::remove_all(suite);
  }
  static Result blender(const std::vector<std::string>& args) {
    Result r = run(std::vector<std::string>{"blender"} + args, suite);
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    return r;
  }
  static void make_scene(const fs::path& blend, const std::vector<std::string>& args) {
    blender(std::vector<std::string>{"-b", "--factory-startup", "-noaudio", "--python",
                                     kMakeScene.string(), "--", blend.string()} +
            args);
    ASSERT_TRUE(fs::exists(blend));
  }
  static fs::path blend() {
    fs::path b = suite / "scene.blend";
    if (!fs::exists(b)) make_scene(b, {"--samples", "16"});
    return b;
  }
  // `blender -b scene.blend -F OPEN_EXR -f 1` (the file says 32-bit float). Paths are absolute:
  // Blender resolves relative ones against $PWD, not its working directory.
  static Image own_frame() {
    if (!fs::exists(suite / "own_1.exr"))
      blender({"-b", "-noaudio", "-Y", blend().string(), "-o", (suite / "own_#").string(), "-F",
               "OPEN_EXR", "-f", "1"});
    return read_image(suite / "own_1.exr");
  }
  // `blender -b scene.blend -F OPEN_EXR -a`: frames 1-3.
  static Image own_animation(int frame) {
    if (!fs::exists(suite / "anim_0001.exr"))
      blender({"-b", "-noaudio", "-Y", blend().string(), "-o", (suite / "anim_####").string(), "-F",
               "OPEN_EXR", "-a"});
    return read_image(suite / ("anim_000" + std::to_string(frame) + ".exr"));
  }

  fs::path dir;
  void SetUp() override {
    dir = suite / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(dir);
  }
  // dispatcher render ARGS..., under mpirun with `np` ranks (0: no mpirun at all).
  Result render(int np, const std::vector<std::string>& args) {
    std::vector<std::string> argv = np ? mpirun(np) : std::vector<std::string>{};
    argv.push_back(kBinary.string());
    argv.push_back("render");
    return run(argv + args, dir);
  }
  std::vector<std::string> scene(const std::string& out) {
    return {blend().string(), "-o", out,         "--width", "64", "--height", "48",
            "--spp",          "16", "--threads", "1"};
  }
};
fs::path BlenderEndToEnd::suite;

}  // namespace

TEST_F(BlenderEndToEnd, TilesAreBitIdenticalToBlendersOwnFrame) {
  const Image ref = own_frame();
  ASSERT_TRUE(ref.ok());
  struct Case {
    int np;
    std::vector<std::string> cut;
  };
  std::vector<Case> cases{{3, {"--bucket-size", "16"}},
                          {2, {"--bucket-size", "37"}},
                          {0, {"--bucket", "frames"}}};  // the whole frame in one bucket
  for (auto& c : cases) {
    std::string out = "np" + std::to_string(c.np) + "_" + c.cut.back() + ".exr";
    Result r = render(c.np, scene(out) + c.cut);
    ASSERT_EQ(r.code, 0) << r.err;
    Image img = read_image(dir / out);
    ASSERT_EQ(img.channels, 4) << out;  // RGBA, as Blender writes it
    EXPECT_TRUE(same_pixels(img, ref)) << out;
  }
}

// [blender] color_management = "srgb": the linear frame sRGB-encoded, as the other engines.
// (The .blend's own view transform is blender_corpus_e2e.cpp's.)
TEST_F(BlenderEndToEnd, PngWithSrgbColorManagementIsTheSrgbEncodedFrame) {
  Result r =
      render(2, scene("frame.png") + std::vector<std::string>{"--bucket-size", "16", "--set",
                                                              "blender.color_management=srgb"});
  ASSERT_EQ(r.code, 0) << r.err;
  const Image ref = own_frame();
  auto in = OIIO::ImageInput::open((dir / "frame.png").string());
  ASSERT_TRUE(in);
  ASSERT_EQ(in->spec().nchannels, 4);
  std::vector<unsigned char> png(size_t(64) * 48 * 4);
  ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, png.data()));
  long long off = 0;
  for (size_t i = 0; i < png.size(); ++i) {
    float v = ref.pixels[i];
    float encoded = i % 4 == 3 ? std::clamp(v, 0.f, 1.f) : dispatcher::srgb_encode(v);
    off += png[i] != std::lround(encoded * 255.f);
  }
  EXPECT_EQ(off, 0) << "values off the sRGB encoding (dither?)";
}

TEST_F(BlenderEndToEnd, SampleRangesAddUpToTheFullRender) {
  Result r = render(3, scene("samples.exr") +
                           std::vector<std::string>{"--bucket", "samples", "--bucket-size", "5"});
  ASSERT_EQ(r.code, 0) << r.err;
  json rep = json::parse(slurp(dir / "samples.exr.report.json"));
  EXPECT_EQ(rep["buckets"].size(), 4u);  // [0,5) [5,10) [10,15) [15,16)
  EXPECT_TRUE(same_pixels(read_image(dir / "samples.exr"), own_frame(), 1e-6));
}

TEST_F(BlenderEndToEnd, AnimationMatchesBlendersOwnAnimationRender) {
  // The frames from the .blend's own range (frames = "scene"), frame x tile buckets.
  std::ofstream(dir / "anim.toml") << "scene = \"" << blend().string() << "\"\n"
                                   << "output = \"out/shot_####.exr\"\n"
                                   << "width = 64\nheight = 48\nspp = 16\nthreads = 1\n"
                                   << "frames = \"scene\"\nbucket_size = 24\n";
  Result r = render(3, {"anim.toml"});
  ASSERT_EQ(r.code, 0) << r.err;
  for (int f = 1; f <= 3; ++f) {
    std::string name = "shot_000" + std::to_string(f) + ".exr";
    EXPECT_TRUE(same_pixels(read_image(dir / "out" / name), own_animation(f))) << name;
  }
  EXPECT_FALSE(
      same_pixels(read_image(dir / "out/shot_0001.exr"), read_image(dir / "out/shot_0003.exr")))
      << "the cube does not move";
}

TEST_F(BlenderEndToEnd, ScriptsInTheFileRunOnlyWhenTrusted) {
  const fs::path marker = dir / "marker";
  make_scene(dir / "autoexec.blend", {"--autoexec-marker", marker.string()});
  std::vector<std::string> args{(dir / "autoexec.blend").string(),
                                "-o",
                                "a.exr",
                                "--width",
                                "64",
                                "--height",
                                "48",
                                "--spp",
                                "4",
                                "--threads",
                                "1"};
  Result r = render(2, args);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(marker)) << "a script stored in the .blend ran without --trust-scene";
  EXPECT_NE(r.err.find("--trust-scene"), std::string::npos) << r.err;

  r = render(2, args + std::vector<std::string>{"--trust-scene"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(marker)) << "--trust-scene did not let the file's script run";
}

// Rank 0 reads the file's defaults first (resolution, samples, colour management), so it is
// the one that finds the file unreadable, before any worker prepares.
TEST_F(BlenderEndToEnd, ACorruptFileFailsBeforeAnyBucket) {
  {
    std::ofstream f(dir / "corrupt.blend", std::ios::binary);
    std::mt19937 rng(1);
    for (int i = 0; i < 4096; ++i) f.put(char(rng()));
  }
  Result r = render(3, {"corrupt.blend", "-o", "c.exr", "--width", "64", "--height", "48"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("corrupt.blend"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("Error: File format is not supported"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "c.exr"));
  EXPECT_FALSE(fs::exists(dir / "c.exr.report.json"));
}

TEST_F(BlenderEndToEnd, ASceneWithoutCameraFailsClearly) {
  make_scene(dir / "nocam.blend", {"--no-camera"});
  Result r = render(2, {"nocam.blend", "-o", "n.exr", "--width", "64", "--height", "48"});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("Error: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("camera"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "n.exr"));
}

// A Blender that dies, or hangs past --bucket-timeout, in its second bucket: the rank starts a
// new one, the bucket is tried again, and the frame is still Blender's own.
TEST_F(BlenderEndToEnd, ABlenderThatDiesOrHangsIsRestartedAndItsBucketRetried) {
  for (std::string kind : {"crash", "hang"}) {
    const std::string blend = (dir / (kind + ".blend")).string();
    make_scene(blend, {"--samples", "16", "--misbehave", kind, "--marker", (dir / kind).string()});
    Result r = render(2, {blend, "-o", kind + ".exr", "--width", "64", "--height", "48", "--spp",
                          "16", "--threads", "1", "--bucket-size", "16", "--bucket-timeout", "3",
                          "--trust-scene"});  // the misbehaviour is a script in the file
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find(kind == "crash" ? "killed by signal 9" : "bucket_timeout"),
              std::string::npos)
        << r.err;
    json rep = json::parse(slurp(dir / (kind + ".exr.report.json")));
    EXPECT_EQ(rep["workers"][0]["engine_starts"], 2) << kind;
    int retried = 0;
    for (auto& b : rep["buckets"]) retried += b["attempts"].get<int>() > 1;
    EXPECT_EQ(retried, 1) << kind;
    // Blender's own frame of the same file (-Y: without the misbehaving script). Each
    // generated file is a little different (make_scene.py is not bit-reproducible).
    blender({"-b", "-noaudio", "-Y", blend, "-o", (dir / (kind + "_own_#")).string(), "-F",
             "OPEN_EXR", "-f", "1"});
    EXPECT_TRUE(
        same_pixels(read_image(dir / (kind + ".exr")), read_image(dir / (kind + "_own_1.exr"))))
        << kind;
  }
}

TEST_F(BlenderEndToEnd, OneBlenderStartPerRank) {
  Result r = render(3, scene("one.exr") + std::vector<std::string>{"--bucket-size", "8"});
  ASSERT_EQ(r.code, 0) << r.err;
  json rep = json::parse(slurp(dir / "one.exr.report.json"));
  ASSERT_EQ(rep["workers"].size(), 2u);
  int buckets = 0;
  for (auto& w : rep["workers"]) {
    EXPECT_EQ(w["engine_starts"], 1) << w.dump();
    buckets += w["buckets"].get<int>();
  }
  EXPECT_EQ(buckets, 48);  // 8 x 6 tiles of 8 px, all on those two Blenders
}

TEST_F(BlenderEndToEnd, MissingBlenderIsAnErrorBeforeAnyRankStarts) {
  Result r = run(
      {kBinary.string(), "render", (kSource / "jobs/blender/demo.blend").string(), "-o", "m.exr"},
      dir, {{"PATH", "/nonexistent"}});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("'blender' program was not found on PATH"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "m.exr"));
}
