// POV-Ray's own example scenes dispatched on 3 ranks against `povray`'s image of the whole
// frame: every scene bit-identical, or carrying the note that names the feature that makes a
// split differ (scripts/povray-examples runs the whole example set the same way).
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>

using namespace e2e;
using nlohmann::json;

namespace {

const fs::path kExamples = "/usr/share/doc/povray/examples";

struct Example {
  const char* scene;  // under kExamples
  const char* note;   // what the run's note must name; nullptr: no note, the same pixels
};

// Small and quick at 64x48; camera kinds, lights, object kinds, media, photons, textures, and
// the features that no split reproduces.
const Example kCorpus[] = {
    {"camera/cylinder1.pov", nullptr},
    {"camera/fisheye.pov", nullptr},
    {"camera/focalblur.pov", nullptr},
    {"camera/orthographic.pov", nullptr},
    {"camera/spherical.pov", nullptr},
    {"lights/circular.pov", nullptr},
    {"lights/spotlite.pov", nullptr},
    {"lights/parallel_lights.pov", nullptr},
    {"lights/phot_met_glass.pov", nullptr},
    {"objects/blob.pov", nullptr},
    {"objects/fractal1.pov", "julia_fractal"},  // identical at this size; noted (README)
    {"objects/isosurfaces.pov", nullptr},
    {"objects/lathe1a.pov", nullptr},
    {"objects/mesh2.pov", nullptr},
    {"objects/prism1.pov", nullptr},
    {"objects/sor1.pov", nullptr},
    {"objects/superel1.pov", nullptr},
    {"objects/torus1.pov", nullptr},
    {"objects/ttf1.pov", nullptr},
    {"interior/media/media1.pov", nullptr},
    {"textures/interior_texture.pov", nullptr},
    {"lights/arealit3.pov", "an area_light with jitter"},
    {"advanced/mtmand.pov", "the scene uses crand"},
    {"radiosity/radiosity2.pov", "radiosity: one pretrace of the whole frame"},
};

struct PovrayCorpus : DispatcherTest, ::testing::WithParamInterface<Example> {};

// Values of two 8-bit images that differ, and the largest difference (in 8-bit steps).
std::pair<long, int> differences(const Image& a, const Image& b) {
  long n = 0;
  int largest = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    const int d = std::abs(int(a.pixels[i] * 255.0f + 0.5f) - int(b.pixels[i] * 255.0f + 0.5f));
    n += d > 0;
    largest = std::max(largest, d);
  }
  return {n, largest};
}

}  // namespace

TEST_P(PovrayCorpus, BitIdenticalToPovrayOrNotedWhy) {
  const Example& ex = GetParam();
  const fs::path scene = kExamples / ex.scene;
  ASSERT_TRUE(fs::exists(scene)) << scene << ": povray-examples is not installed";
  write("none.ini", "");
  const std::vector<std::string> aa{"+A0.3", "+AM1", "+R3", "+J", "+Q9"};
  auto own =
      run(std::vector<std::string>{"povray", "-D", "-V", "+I" + scene.string(), "+Oown.png", "+W64",
                                   "+H48", "+FN8", "+WT1", "+L" + scene.parent_path().string(),
                                   "+L/usr/share/povray-3.7/include"} +
              aa,
          dir, {{"POVINI", (dir / "none.ini").string()}});
  ASSERT_EQ(own.code, 0) << own.err;
  auto r =
      render(3, {scene.string(), "--engine", "povray", "-o", "d.png", "--width", "64", "--height",
                 "48", "--bucket-size", "32", "--threads", "1", "--set", "povray.antialias=0.3"});
  ASSERT_EQ(r.code, 0) << r.err;
  json rep = json::parse(slurp(dir / "d.png.report.json"));
  std::string explaining;  // the notes that name a feature no split reproduces
  for (const std::string note : rep["notes"])
    if (note.rfind("povray: the scene uses ", 0) == 0 || note.rfind("povray: radiosity", 0) == 0)
      explaining += note + "\n";
  Image a = read_image(dir / "own.png"), b = read_image(dir / "d.png");
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  const auto [n, largest] = differences(a, b);
  std::printf("%s: %ld of %zu values differ (largest %d/255)%s\n", ex.scene, n, a.pixels.size(),
              largest, explaining.empty() ? "" : ", noted");
  if (ex.note) {
    EXPECT_NE(explaining.find(ex.note), std::string::npos) << explaining;
  } else {
    EXPECT_EQ(explaining, "") << "a note where the scene has no such feature";
    EXPECT_EQ(n, 0) << ex.scene << " differs from povray's image without a note saying why";
  }
}

INSTANTIATE_TEST_SUITE_P(Examples, PovrayCorpus, ::testing::ValuesIn(kCorpus),
                         [](const ::testing::TestParamInfo<Example>& info) {
                           std::string name = info.param.scene;
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name.substr(0, name.size() - 4);  // without "_pov"
                         });
