// A corpus of .blend files (made by make_scene.py) that exercise what a .blend says about its
// own render: Filmic and Standard views, looks, exposure and gamma, the output's override of
// the view, the resolution percentage, several cameras and view layers, the current frame and
// the frame range, a transparent film, 16-bit PNG and TIFF. For each, `dispatcher render X.blend -o
// X.png` under `mpirun -np 3`, with no other option, against `blender -b X.blend -F PNG -f N`: the
// same integers in the file. The corpus files set render.dither_intensity to 0 (Blender's dither is
// its own noise).
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <ostream>

using namespace e2e;
using nlohmann::json;

namespace {

const fs::path kMakeScene = kSource / "jobs/blender/make_scene.py";

// An image's stored values, alpha as the file has it (OpenImageIO would otherwise convert
// unassociated alpha to associated on reading).
struct RawImage {
  int width = 0, height = 0, channels = 0, bits = 0;
  bool unassociated = false;
  std::vector<std::uint16_t> values;
};

RawImage read_raw(const fs::path& p) {
  RawImage img;
  OIIO::ImageSpec hint;
  hint.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(p.string(), &hint);
  if (!in) return img;
  const OIIO::ImageSpec& spec = in->spec();
  img.width = spec.width, img.height = spec.height, img.channels = spec.nchannels;
  img.bits = spec.format == OIIO::TypeDesc::UINT16 ? 16 : 8;
  img.unassociated = spec.get_int_attribute("oiio:UnassociatedAlpha", 0) != 0;
  img.values.resize(size_t(img.width) * img.height * img.channels);
  in->read_image(0, 0, 0, img.channels, OIIO::TypeDesc::UINT16, img.values.data());
  if (img.bits == 8)  // read as 16 bit: back to the file's 8-bit values
    for (auto& v : img.values) v = std::uint16_t(v / 257);
  return img;
}

// Identical integers, or how many differ and by how much.
::testing::AssertionResult same_values(const RawImage& got, const RawImage& own) {
  if (!got.width || !own.width) return ::testing::AssertionFailure() << "an image is missing";
  if (got.width != own.width || got.height != own.height || got.channels != own.channels ||
      got.bits != own.bits)
    return ::testing::AssertionFailure()
           << "dispatcher " << got.width << "x" << got.height << "x" << got.channels << " at "
           << got.bits << " bit, Blender " << own.width << "x" << own.height << "x" << own.channels
           << " at " << own.bits << " bit";
  if (got.unassociated != own.unassociated)
    return ::testing::AssertionFailure() << "the alpha association differs";
  long long differ = 0;
  int worst = 0;
  for (size_t i = 0; i < got.values.size(); ++i)
    if (got.values[i] != own.values[i]) {
      ++differ;
      worst = std::max(worst, std::abs(int(got.values[i]) - int(own.values[i])));
    }
  if (differ)
    return ::testing::AssertionFailure()
           << differ << " of " << got.values.size() << " values differ, worst by " << worst;
  return ::testing::AssertionSuccess();
}

struct Entry {
  std::string name;
  std::vector<std::string> args;  // make_scene.py's, besides the corpus' own
  int frame = 1;                  // the file's current frame: Blender's -f
  std::string format = "PNG";     // Blender's -F, and the dispatcher's output
};

std::ostream& operator<<(std::ostream& o, const Entry& e) { return o << e.name; }

const std::vector<Entry>& corpus() {
  static const std::vector<Entry> entries{
      {"filmic", {}},
      {"standard", {"--view", "Standard"}},
      {"filmic_look", {"--look", "Medium High Contrast"}},
      {"filmic_exposure_gamma", {"--exposure", "1.25", "--gamma", "1.5"}},
      {"standard_look_exposure_gamma",
       {"--view", "Standard", "--look", "Low Contrast", "--exposure", "-0.7", "--gamma", "0.6"}},
      {"output_override", {"--output-view", "Standard", "--exposure", "0.4"}},
      {"percentage_odd_false_color",
       {"--width", "101", "--height", "77", "--percentage", "63", "--view", "False Color"}},
      {"percentage_half_third_camera",
       {"--width", "128", "--height", "96", "--percentage", "50", "--cameras", "3"}},
      {"view_layers", {"--view-layers", "3", "--first-layer-off"}},
      {"current_frame", {"--frames", "1-3", "--frame-current", "3"}, 3},
      {"transparent", {"--transparent", "--look", "Medium Contrast"}},
      {"png16", {"--color-depth", "16", "--exposure", "0.5", "--transparent"}},
      {"tiff8", {"--format", "TIFF", "--transparent", "--gamma", "1.2"}, 1, "TIFF"},
      {"tiff16", {"--format", "TIFF", "--color-depth", "16", "--transparent"}, 1, "TIFF"},
  };
  return entries;
}

// The corpus' own settings: small, fast, no dither, no adaptive sampling nor denoising
// (make_scene's defaults), the file's output format.
std::vector<std::string> corpus_args(const Entry& e) {
  std::vector<std::string> a{"--samples", "4"};
  if (std::find(e.args.begin(), e.args.end(), "--format") == e.args.end())
    a = a + std::vector<std::string>{"--format", "PNG"};
  return a + std::vector<std::string>{"--dither", "0"} + e.args;
}

struct CorpusTest : DispatcherTest {
  Result blender(const std::vector<std::string>& args) {
    Result r = run(std::vector<std::string>{"blender"} + args, dir);
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    return r;
  }
  fs::path make_scene(const std::string& name, const std::vector<std::string>& args) {
    fs::path blend = dir / (name + ".blend");
    blender(std::vector<std::string>{"-b", "--factory-startup", "-noaudio", "--python",
                                     kMakeScene.string(), "--", blend.string()} +
            args);
    EXPECT_TRUE(fs::exists(blend));
    return blend;
  }
  // Blender's own image of `frame` (`-F FORMAT -f N`; -t 1: Blender is reproducible on one
  // thread). Paths are absolute: Blender resolves relative ones against $PWD.
  fs::path own(const fs::path& blend, const std::string& format, int frame) {
    blender({"-b", "-noaudio", "-Y", "-t", "1", blend.string(), "-o", (dir / "own_#").string(),
             "-F", format, "-f", std::to_string(frame)});
    return dir / ("own_" + std::to_string(frame) + (format == "TIFF" ? ".tif" : ".png"));
  }
};

struct BlenderCorpus : CorpusTest, ::testing::WithParamInterface<Entry> {};

}  // namespace

TEST_P(BlenderCorpus, DefaultRenderIsBlendersOwnImage) {
  const Entry& e = GetParam();
  const fs::path blend = make_scene(e.name, corpus_args(e));
  const std::string out = e.name + (e.format == "TIFF" ? ".tif" : ".png");
  Result r = render(3, {blend.string(), "-o", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(same_values(read_raw(dir / out), read_raw(own(blend, e.format, e.frame))))
      << e.name << "\n"
      << r.err;

  // Every defaulted value came from the file, and the report says so.
  json job = json::parse(slurp(dir / (out + ".report.json")))["job"];
  for (auto* key : {"width", "height", "spp", "frames"})
    EXPECT_NE(job["origins"][key].get<std::string>().find(e.name + ".blend"), std::string::npos)
        << key << ": " << job["origins"].dump();
  EXPECT_EQ(job["frames"], json::array({e.frame}));
  EXPECT_EQ(job["spp"], 4);
  EXPECT_FALSE(job["display_transform"].is_null());
  EXPECT_NE(r.err.find("from " + e.name + ".blend: "), std::string::npos) << r.err;
}

INSTANTIATE_TEST_SUITE_P(Files, BlenderCorpus, ::testing::ValuesIn(corpus()),
                         [](const auto& info) { return info.param.name; });

// --frames scene: the file's range, each frame Blender's own (`-a`).
TEST_F(CorpusTest, SceneRangeIsBlendersOwnAnimation) {
  const fs::path blend =
      make_scene("anim", {"--samples", "4", "--format", "PNG", "--dither", "0", "--frames", "2-4",
                          "--frame-current", "3", "--look", "High Contrast"});
  Result r = render(3, {blend.string(), "--frames", "scene", "-o", "shot_#.png"});
  ASSERT_EQ(r.code, 0) << r.err;
  blender({"-b", "-noaudio", "-Y", "-t", "1", blend.string(), "-o", (dir / "own_#").string(), "-F",
           "PNG", "-a"});
  for (int f = 2; f <= 4; ++f)
    EXPECT_TRUE(same_values(read_raw(dir / ("shot_" + std::to_string(f) + ".png")),
                            read_raw(dir / ("own_" + std::to_string(f) + ".png"))))
        << "frame " << f;
  EXPECT_FALSE(fs::exists(dir / "shot_1.png"));
  EXPECT_FALSE(fs::exists(dir / "shot_5.png"));
}

// A job's own values win over the file's, and a note says so.
TEST_F(CorpusTest, TheJobsOwnValuesWin) {
  const fs::path blend = make_scene("half", {"--samples", "4", "--format", "PNG", "--width", "128",
                                             "--height", "96", "--percentage", "50"});
  write("job.toml", "scene = \"half.blend\"\nwidth = 40\n");
  Result r = render(3, {"job.toml", "--height", "30", "--spp", "2", "-o", "small.png"});
  ASSERT_EQ(r.code, 0) << r.err;
  RawImage img = read_raw(dir / "small.png");
  EXPECT_EQ(img.width, 40);
  EXPECT_EQ(img.height, 30);
  EXPECT_NE(r.err.find("the job's own values win over half.blend's"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("width 40 (job.toml:2:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the file says 64)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("spp 2 (command line (--spp); the file says 4)"), std::string::npos)
      << r.err;
  json job = json::parse(slurp(dir / "small.png.report.json"))["job"];
  EXPECT_EQ(job["origins"]["width"].get<std::string>().rfind("job.toml:2:", 0), 0u);
  EXPECT_EQ(job["origins"]["height"], "command line (--height)");
  EXPECT_EQ(job["origins"]["bit_depth"], "default");
}

// What cannot be reproduced is refused or said, never dropped silently.
TEST_F(CorpusTest, CurveMappingIsRefusedForPngAndDitherIsNoted) {
  const fs::path curve =
      make_scene("curve", {"--samples", "2", "--format", "PNG", "--curve-mapping"});
  Result r = render(3, {curve.string(), "-o", "curve.png"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("curve.blend: scene.view_settings.use_curve_mapping is on"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "curve.png"));
  r = render(3, {curve.string(), "-o", "curve.exr"});  // linear: no view transform to apply
  EXPECT_EQ(r.code, 0) << r.err;

  const fs::path dither = make_scene("dither", {"--samples", "2", "--format", "PNG"});
  r = render(3, {dither.string(), "-o", "dither.png"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("dither (render.dither_intensity 1) is not applied"), std::string::npos)
      << r.err;
}
