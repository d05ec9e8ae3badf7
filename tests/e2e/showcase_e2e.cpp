// The showcase jobs (jobs/caustic.toml, dof.toml, cornell.toml) rendered by the real
// dispatcher under mpirun with 3 ranks, at the reduced size of their reference images
// (jobs/reference/, rendered with 16 to 8 times the samples and another seed), with the job's
// own samples. Each is rendered twice, with seeds 0 and 1: the difference between those two
// measures the noise, sqrt(2) times one render's. Against the reference a render differs by
// its own noise and the reference's smaller one, so its RMSE must stay below the two seeds'
// RMSE; the mean brightness must agree within 3 %.
#include "harness.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ostream>

namespace e2e {
namespace {

struct Showcase {
  const char* name;
  int width, height;
};

void PrintTo(const Showcase& s, std::ostream* os) {
  *os << s.name << " " << s.width << "x" << s.height;
}

double rmse(const Image& a, const Image& b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    const double d = std::clamp(a.pixels[i], 0.0f, 1.0f) - std::clamp(b.pixels[i], 0.0f, 1.0f);
    sum += d * d;
  }
  return std::sqrt(sum / a.pixels.size());
}

double mean(const Image& a) {
  double sum = 0;
  for (float v : a.pixels) sum += std::clamp(v, 0.0f, 1.0f);
  return sum / a.pixels.size();
}

class ShowcaseJobs : public DispatcherTest, public ::testing::WithParamInterface<Showcase> {};

TEST_P(ShowcaseJobs, RendersCloseToItsReference) {
  const Showcase s = GetParam();
  const fs::path job = kSource / "jobs" / (std::string(s.name) + ".toml");
  const Image reference =
      read_image(kSource / "jobs" / "reference" / (std::string(s.name) + ".exr"));
  ASSERT_TRUE(reference.ok()) << s.name;
  ASSERT_EQ(reference.width, s.width);
  ASSERT_EQ(reference.height, s.height);
  Image renders[2];
  for (int seed = 0; seed < 2; ++seed) {
    const fs::path out = dir / (std::string(s.name) + std::to_string(seed) + ".exr");
    const auto start = std::chrono::steady_clock::now();
    const Result r =
        render(3, {job.string(), "-o", out.string(), "--width", std::to_string(s.width), "--height",
                   std::to_string(s.height), "--seed", std::to_string(seed)});
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ASSERT_EQ(r.code, 0) << r.err;
    std::printf("%s seed %d: %dx%d in %.1fs\n", s.name, seed, s.width, s.height, seconds);
    renders[seed] = read_image(out);
    ASSERT_TRUE(renders[seed].ok());
    ASSERT_EQ(renders[seed].pixels.size(), reference.pixels.size());
  }
  const double error = rmse(renders[0], reference), noise = rmse(renders[0], renders[1]);
  const double m = mean(renders[0]), mr = mean(reference);
  std::printf(
      "%s: RMSE against the reference %.4f, between seeds %.4f (one render's noise "
      "%.4f); mean %.4f, reference %.4f (%+.2f %%)\n",
      s.name, error, noise, noise / std::sqrt(2.0), m, mr, 100 * (m / mr - 1));
  EXPECT_GT(noise, 0);  // two seeds, two images
  EXPECT_LT(error, noise);
  EXPECT_NEAR(m / mr, 1, 0.03);
}

INSTANTIATE_TEST_SUITE_P(Jobs, ShowcaseJobs,
                         ::testing::Values(Showcase{"caustic", 160, 120}, Showcase{"dof", 120, 80},
                                           Showcase{"cornell", 120, 120}),
                         [](const auto& info) { return std::string(info.param.name); });

// The caustic map is built once on rank 0 and broadcast (Engine::build_resource); the image
// is bit for bit the one a single process renders with the map it builds itself.
TEST_F(DispatcherTest, CausticMapFromRankZeroRendersLikeOneProcess) {
  const fs::path job = kSource / "jobs" / "caustic.toml";
  const std::vector<std::string> size{"--width", "80", "--height", "60", "--spp", "4"};
  const Result shared =
      render(3, std::vector<std::string>{job.string(), "-o", (dir / "shared.exr").string()} + size);
  ASSERT_EQ(shared.code, 0) << shared.err;
  EXPECT_NE(shared.err.find("built once on rank 0 and broadcast"), std::string::npos) << shared.err;
  const Result own =
      render(0, std::vector<std::string>{job.string(), "-o", (dir / "own.exr").string()} + size);
  ASSERT_EQ(own.code, 0) << own.err;
  EXPECT_NE(own.err.find("built on every rank"), std::string::npos) << own.err;
  const Image a = read_image(dir / "shared.exr"), b = read_image(dir / "own.exr");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a.pixels, b.pixels);
}

}  // namespace
}  // namespace e2e
