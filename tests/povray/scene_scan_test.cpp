// The POV-Ray scene scan: the words of a scene and of what it includes, and the notes for
// features no split of the frame reproduces.
#include "adapters/povray/scene_scan.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>

using namespace dispatcher::povray;
namespace fs = std::filesystem;

namespace {

struct SceneScanTest : ::testing::Test {
  fs::path dir = fs::temp_directory_path() / ("scene_scan_" + std::to_string(getpid()));
  void SetUp() override { fs::create_directories(dir / "lib"); }
  void TearDown() override { fs::remove_all(dir); }
  void write(const fs::path& name, const std::string& text) { std::ofstream(dir / name) << text; }
  bool noted(const std::vector<std::string>& notes, const std::string& what) {
    for (auto& n : notes)
      if (n.find(what) != std::string::npos) return true;
    return false;
  }
};

}  // namespace

TEST_F(SceneScanTest, ReadsIncludesFromTheSceneDirectoryAndTheLibraryButNotComments) {
  write("scene.pov",
        "// crand in a comment\n/* subsurface /* nested */ */\n#include \"parts.inc\"\n"
        "#include \"lib.inc\"\n#include \"missing.inc\"\nsphere { 0, 1 texture { T } }\n");
  write("parts.inc", "global_settings { radiosity { count 35 } }\n#include \"parts.inc\"\n");
  write("lib/lib.inc",
        "#declare F = finish { crand 0.1 }\n#declare T = texture { finish { F } }\n"
        "#declare Unused = texture { finish { subsurface { translucency 1 } } }\n"
        "#macro M(A) #local L = finish { irid { 0.3 } }; sphere { A, 1 finish { L } } #end\n");
  SceneScan scan = scan_scene(dir / "scene.pov", dir / "lib");
  EXPECT_TRUE(scan.has("sphere"));
  EXPECT_TRUE(scan.has("radiosity")) << "from the scene's directory";
  EXPECT_TRUE(scan.has("crand")) << "from the library, through T and F";
  EXPECT_FALSE(scan.has("subsurface")) << "comments and unused declarations are not counted";
  EXPECT_FALSE(scan.has("irid")) << "an unused macro";
  write("calls.pov", "#include \"lib.inc\"\nM(<0, 1, 0>)\n");
  EXPECT_TRUE(scan_scene(dir / "calls.pov", dir / "lib").has("irid")) << "a used macro, its #local";
  EXPECT_EQ(scan.files.size(), 3u) << "each file once, a missing one skipped";
}

TEST_F(SceneScanTest, NotesNameTheFeatureAndWhy) {
  write("a.pov",
        "light_source { 0 color 1 area_light x, y, 4, 4 jitter }\n"
        "sphere { 0, 1 texture { finish { crand 0.2 } } }\n"
        "global_settings { photons { count 1000 } radiosity { } }\n");
  const SceneScan scan = scan_scene(dir / "a.pov", dir / "lib");
  auto one = split_notes(scan, 1);
  EXPECT_TRUE(noted(one, "uses crand"));
  EXPECT_TRUE(noted(one, "uses an area_light with jitter"));
  EXPECT_FALSE(noted(one, "uses subsurface"));
  EXPECT_FALSE(noted(one, "julia_fractal"));
  EXPECT_FALSE(noted(one, "threads per bucket")) << "one thread is reproducible";
  auto two = split_notes(scan, 2);
  EXPECT_TRUE(noted(two, "photons with 2 threads per bucket"));
  EXPECT_TRUE(noted(two, "radiosity with 2 threads per bucket"));

  write("r.pov", "rainbow { angle 42 width 5 jitter 0.01 }\n");
  EXPECT_TRUE(
      noted(split_notes(scan_scene(dir / "r.pov", dir / "lib"), 1), "uses a rainbow with jitter"));

  write("j.pov", "julia_fractal { <-0.08, 0, -0.8, 0> quaternion sqr max_iteration 8 }\n");
  EXPECT_TRUE(noted(split_notes(scan_scene(dir / "j.pov", dir / "lib"), 1),
                    "uses a julia_fractal: POV-Ray computes its normals"));

  write("b.pov", "light_source { 0 color 1 area_light x, y, 4, 4 }\nsphere { 0, 1 }\n");
  EXPECT_TRUE(split_notes(scan_scene(dir / "b.pov", dir / "lib"), 2).empty())
      << "an area light without jitter splits exactly";
}
