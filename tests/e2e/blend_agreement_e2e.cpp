// The .blend agreement corpus (jobs/blender/make_agreement_corpus.py) in small: the Cornell box
// under an area light and under an emitting panel, and the checker floor, at 32x32, Cycles against
// the built-in path model on the export through `dispatcher compare`. scripts/blend-agreement runs
// the whole corpus at full size.
#include "blender_fixture.h"

using namespace e2e;

namespace {

const fs::path kMakeCorpus = kSource / "jobs/blender/make_agreement_corpus.py";

struct BlendAgreement : BlenderTest {
  // The corpus scene `name` at 32x32; `compare` of it at `spp` samples each; the built-in
  // row's RMSE against Cycles, in 1/255.
  double agreement(const std::string& name, int spp) {
    Result made = run({"blender", "-b", "--factory-startup", "-noaudio", "--python",
                       kMakeCorpus.string(), "--", dir.string(), "--scene", name, "--width", "32",
                       "--height", "32", "--samples", std::to_string(spp)},
                      dir);
    EXPECT_EQ(made.code, 0) << made.out << made.err;
    Result r = run({kBinary.string(), "compare", name + ".blend", "--engines", "blender,builtin",
                    "--set", "builtin.model=path", "--spp", std::to_string(spp), "--width", "32",
                    "--height", "32", "-o", name},
                   dir);
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    return rmse_from_cycles(dir / name / "compare.json",
                            name + " at " + std::to_string(spp) + " samples");
  }
};

}  // namespace

// The area light reaches the built-in engine twice: as the light_source that lights the box and
// as the emitter that only mirrors and glass show; Cycles' pixel filter as the path model's.
TEST_F(BlendAgreement, CornellBoxUnderAnAreaLight) {
  const double rmse = agreement("cornell", 256);
  const std::string pov = slurp(dir / "cornell/cornell.pov");
  EXPECT_NE(pov.find("no_image no_shadow no_radiosity"), std::string::npos) << pov.substr(0, 3000);
  EXPECT_NE(slurp(dir / "cornell/cornell.settings.txt").find("builtin.pixel_filter=1.5"),
            std::string::npos);
  // Measured 2.31/255, mostly noise; 5.64/255 before the corpus had Lambert's diffuse and the
  // path model Cycles' pixel filter.
  EXPECT_LT(rmse, 3.5);
}

TEST_F(BlendAgreement, CornellBoxUnderAnEmittingPanel) {
  const double rmse = agreement("cornell_panel", 1024);
  // Measured 2.67/255, mostly noise (the panel's light converges slowest); 8.63/255 before.
  EXPECT_LT(rmse, 4.0);
}

// Blender's procedural Checker Texture on a Diffuse BSDF reaches the built-in engine as
// POV-Ray's checker over the floor's generated coordinates, the same squares and colours.
TEST_F(BlendAgreement, ProceduralCheckerFloorIsTheSameChecker) {
  const double rmse = agreement("floor_checker", 64);
  const std::string pov = slurp(dir / "floor_checker/floor_checker.pov");
  // Cycles' Color1 second, Cycles' nudge before the floor(), then the texture space.
  EXPECT_NE(pov.find("pigment { checker color rgb <0.1, 0.1, 0.1> color rgb <0.8, 0.8, 0.8> "
                     "scale 1.000001 translate -1e-6 "
                     "matrix <2, 0, 0, 0, 0, 2, 0, 0.333333343, 0, -6, -1, -6> }"),
            std::string::npos)
      << pov.substr(0, 3000);
  EXPECT_EQ(slurp(dir / "floor_checker/floor_checker.notes.txt").find("Checker"),
            std::string::npos);
  // Measured 2.39/255 at 32x32, all noise (the two seeds of each engine are 2.4 apart);
  // 53/255 when the floor was written in the checker's average colour, 91/255 with the squares
  // one off in z, 5.5/255 on a Principled floor (Burley's diffuse).
  EXPECT_LT(rmse, 4.5);
}
