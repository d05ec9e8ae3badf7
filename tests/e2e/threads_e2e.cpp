// End-to-end: the built-in engine renders a triangle mesh bit-identically with one and with
// two threads per rank, alone and under mpirun, in both models: threads share one read-only
// BVH and every sample is a pure function of (pixel, sample).
#include "harness.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

using namespace e2e;

namespace {

// A bumpy mesh2 terrain (shared vertices, 2 * n * n triangles) with a sphere on it and a
// mirror ball, lit by a point light: camera, shadow, diffuse and mirror rays all cross it.
std::string mesh_scene(int n) {
  std::ostringstream s;
  s << "#version 3.7;\nglobal_settings { assumed_gamma 1 }\n"
    << "camera { location <0, 2.2, -3.2> look_at <0, 0, 0.3> }\n"
    << "light_source { <3, 4, -2> rgb 1 }\nbackground { rgb <0.3, 0.4, 0.6> }\n"
    << "mesh2 {\n  vertex_vectors { " << (n + 1) * (n + 1);
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const double x = 4.0 * i / n - 2, z = 4.0 * j / n - 2;
      s << ",\n    <" << x << ", " << 0.25 * std::sin(3 * x) * std::cos(2.5 * z) << ", " << z
        << ">";
    }
  }
  s << "\n  }\n  face_indices { " << 2 * n * n;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int v = j * (n + 1) + i;
      s << ",\n    <" << v << ", " << v + n + 1 << ", " << v + 1 << ">, <" << v + 1 << ", "
        << v + n + 1 << ", " << v + n + 2 << ">";
    }
  }
  s << "\n  }\n  pigment { rgb <0.7, 0.6, 0.4> }\n}\n"
    << "sphere { <0.4, 0.5, 0.2>, 0.35 pigment { rgb <0.9, 0.2, 0.2> } }\n"
    << "sphere { <-0.6, 0.45, 0.6>, 0.3 pigment { rgb 0.9 } finish { reflection 0.8 } }\n";
  return s.str();
}

struct Threads : DispatcherTest {};

}  // namespace

TEST_F(Threads, MeshRendersBitIdenticalWithOneAndTwoThreads) {
  write("mesh.pov", mesh_scene(60));  // 7,200 triangles
  for (const std::string model : {"path", "classic"}) {
    std::vector<float> first;
    for (const auto& [np, threads] :
         std::vector<std::pair<int, std::string>>{{0, "1"}, {0, "2"}, {2, "2"}}) {
      const std::string out = model + "_np" + std::to_string(np) + "_t" + threads + ".exr";
      const Result r =
          render(np, {"mesh.pov", "-o", out, "--engine", "builtin", "--set",
                      "builtin.model=" + model, "--width", "80", "--height", "60", "--spp", "4",
                      "--bucket-size", "24", "--threads", threads, "--no-report"});
      ASSERT_EQ(r.code, 0) << out << ": " << r.err;
      const Image img = read_image(dir / out);
      ASSERT_TRUE(img.ok()) << out;
      ASSERT_EQ(img.width, 80);
      if (first.empty()) {
        first = img.pixels;
        // The picture is not blank: the mesh is lit in places and in shadow in others.
        float lo = 1e30f, hi = 0;
        for (float v : img.pixels) {
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        EXPECT_GT(hi, 0.2f) << model;
        EXPECT_LT(lo, 0.5f * hi) << model;
        continue;
      }
      EXPECT_TRUE(img.pixels == first) << out << " differs from the one-thread render";
    }
  }
}
