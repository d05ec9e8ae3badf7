// The MPICH build (build-mpich/, under mpiexec.mpich) renders the same bits as the Open MPI
// build (build/), with each engine.
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

using namespace e2e;
using nlohmann::json;

namespace {

const fs::path kOpenMpiBinary = DISPATCHER_OPENMPI_BINARY;

struct Mpich : DispatcherTest {
  void expect_like_open_mpi(const std::vector<std::string>& job, const std::string& ext) {
    ASSERT_TRUE(fs::exists(kOpenMpiBinary)) << kOpenMpiBinary << ": build the Open MPI build first";
    // The Open MPI build's tests show its ranks render what one process does.
    Result ompi = run(std::vector<std::string>{kOpenMpiBinary.string(), "render"} + job +
                          std::vector<std::string>{"-o", "openmpi." + ext},
                      dir);
    ASSERT_EQ(ompi.code, 0) << ompi.err;
    Result r = render(3, job + std::vector<std::string>{"-o", "mpich." + ext});
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    json rep = json::parse(slurp(dir / ("mpich." + ext + ".report.json")));
    EXPECT_EQ(rep["ranks"], 3);
    Image a = read_image(dir / ("openmpi." + ext)), b = read_image(dir / ("mpich." + ext));
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a.channels, b.channels);
    EXPECT_TRUE(a.pixels == b.pixels) << "MPICH's image differs from Open MPI's";
  }
};

const char* kPovScene = R"(#include "colors.inc"
camera { location <0, 2, -6> look_at <0, 0.6, 0> angle 50 }
light_source { <4, 6, -5> color White }
plane { y, 0 pigment { checker color rgb 0.9 color rgb 0.2 scale 0.7 } }
sphere { <-1.3, 0.8, 0> 0.8 pigment { Red } finish { phong 0.8 } }
)";

}  // namespace

TEST_F(Mpich, BuiltinRendersLikeTheOpenMpiBuild) {
  expect_like_open_mpi({(kSource / "jobs/scenes/demo.pov").string(), "--width", "64", "--height",
                        "48", "--spp", "4", "--bucket-size", "16", "--threads", "1"},
                       "exr");
}

TEST_F(Mpich, PovrayRendersLikeTheOpenMpiBuild) {
  write("scene.pov", kPovScene);
  expect_like_open_mpi({(dir / "scene.pov").string(), "--engine", "povray", "--width", "64",
                        "--height", "48", "--threads", "1"},
                       "png");
}

TEST_F(Mpich, BlenderRendersLikeTheOpenMpiBuild) {
  expect_like_open_mpi({(kSource / "jobs/blender/demo.blend").string(), "--width", "64", "--height",
                        "48", "--spp", "4", "--bucket-size", "16", "--threads", "1"},
                       "exr");
}
