// Keys a job leaves alone, filled from what the scene says; the user's own values win.
#include "dispatcher/run/scene_defaults.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace dispatcher;
namespace fs = std::filesystem;

namespace {

struct SceneDefaultsTest : ::testing::Test {
  fs::path dir;
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("scene_defaults_test_" + std::to_string(getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir);
    std::ofstream(dir / "shot.blend") << "not read here";
  }
  void TearDown() override { fs::remove_all(dir); }
  Job job(std::vector<Setting> cli = {}) { return load_job(dir / "shot.blend", cli); }
};

SceneDefaults file_says() {
  SceneDefaults d;
  d.width = 480, d.height = 270, d.spp = 64, d.frame = 12;
  d.frames = {10, 11, 12, 13};
  d.property = {{"width", "render.resolution 1920x1080 at 25 %"},
                {"height", "render.resolution 1920x1080 at 25 %"},
                {"spp", "cycles.samples"},
                {"frame", "frame_current"},
                {"frames", "frame_start 10 to frame_end 13"}};
  d.display = DisplayTransform{"/x/config.ocio", "sRGB", "Filmic", "", 0.5f, 1.f, 1.f};
  return d;
}

std::string all(const std::vector<std::string>& notes) {
  std::string s;
  for (auto& n : notes) s += n + "\n";
  return s;
}

}  // namespace

TEST_F(SceneDefaultsTest, FillsWhatTheUserLeftAlone) {
  Job j = job();
  EXPECT_FALSE(j.is_set("width"));
  auto notes = all(apply_scene_defaults(j, file_says()));
  EXPECT_EQ(j.width, 480);
  EXPECT_EQ(j.height, 270);
  EXPECT_EQ(j.spp, 64);
  EXPECT_EQ(j.frames, std::vector<int>{12});
  EXPECT_EQ(j.bit_depth, 8);  // the file says nothing: the default
  ASSERT_TRUE(j.display);
  EXPECT_EQ(j.display->view, "Filmic");
  EXPECT_EQ(j.origin_of("width"), "shot.blend (render.resolution 1920x1080 at 25 %)");
  EXPECT_EQ(j.origin_of("frames"), "shot.blend (frame_current)");
  EXPECT_EQ(j.origin_of("bit_depth"), "default");
  EXPECT_NE(notes.find("from shot.blend: 480x270 (render.resolution 1920x1080 at 25 %), spp 64 "
                       "(cycles.samples), frame 12 (frame_current), colour management: display "
                       "'sRGB', view 'Filmic', exposure 0.5"),
            std::string::npos)
      << notes;
  EXPECT_NE(notes.find("dither (render.dither_intensity 1) is not applied"), std::string::npos)
      << notes;
}

TEST_F(SceneDefaultsTest, TheUsersValuesWinAndANoteSaysSo) {
  Job j =
      job({{"width", "64", "command line (--width)"}, {"frames", "3", "command line (--frames)"}});
  auto notes = all(apply_scene_defaults(j, file_says()));
  EXPECT_EQ(j.width, 64);
  EXPECT_EQ(j.height, 270);
  EXPECT_EQ(j.frames, std::vector<int>{3});
  EXPECT_EQ(j.origin_of("width"), "command line (--width)");
  EXPECT_NE(notes.find("the job's own values win over shot.blend's: width 64 (command line "
                       "(--width); the file says 480), frames 3 (command line (--frames); the "
                       "file's current frame is 12)"),
            std::string::npos)
      << notes;
}

TEST_F(SceneDefaultsTest, FramesSceneTakesTheRange) {
  Job j = job({{"frames", "scene", "command line (--frames)"}});
  apply_scene_defaults(j, file_says());
  EXPECT_EQ(j.frames, (std::vector<int>{10, 11, 12, 13}));
  EXPECT_NE(j.output.filename().string().find("####"), std::string::npos);  // one file a frame
  SceneDefaults none;
  Job k = job({{"frames", "scene", "command line (--frames)"}});
  try {
    apply_scene_defaults(k, none);
    FAIL() << "no range, no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("command line (--frames): key 'frames'"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(SceneDefaultsTest, ColourManagementOnlyForDisplayReferredOutput) {
  Job exr = job({{"output", (dir / "f.exr").string(), "command line (-o)"}});
  SceneDefaults d = file_says();
  d.display_refusal = "scene.view_settings.use_curve_mapping is on";
  auto notes = all(apply_scene_defaults(exr, d));  // EXR: linear, nothing to refuse
  EXPECT_FALSE(exr.display);
  EXPECT_EQ(notes.find("dither"), std::string::npos) << notes;
  Job png = job();
  try {
    apply_scene_defaults(png, d);
    FAIL() << "curve mapping went unnoticed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("shot.blend: scene.view_settings.use_curve_mapping"),
              std::string::npos)
        << e.what();
  }
  Job deep = job({{"bit_depth", "16", "command line (--bit-depth)"}});
  notes = all(apply_scene_defaults(deep, file_says()));
  EXPECT_EQ(notes.find("dither"), std::string::npos) << "Blender dithers 8-bit output only";
}

TEST_F(SceneDefaultsTest, SurvivesTheTripToText) {
  SceneDefaults d = file_says();
  d.bit_depth = 16;
  d.notes = {"a note"};
  SceneDefaults back = scene_defaults_from_text(to_text(d));
  EXPECT_EQ(back.width, d.width);
  EXPECT_EQ(back.spp, d.spp);
  EXPECT_EQ(back.bit_depth, d.bit_depth);
  EXPECT_EQ(back.frame, d.frame);
  EXPECT_EQ(back.frames, d.frames);
  EXPECT_EQ(back.display, d.display);
  EXPECT_EQ(back.property, d.property);
  EXPECT_EQ(back.notes, d.notes);
  EXPECT_FALSE(scene_defaults_from_text(to_text(SceneDefaults{})).width);
}
