#include "dispatcher/run/film.h"

#include "dispatcher/run/partition.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

using namespace dispatcher;
namespace fs = std::filesystem;

namespace {
// A deterministic stand-in for a render: the mean of samples [a, b) of pixel (x, y).
Tile fake_tile(const Bucket& b) {
  Tile t;
  t.bucket = b;
  for (int y = b.rect.y0; y < b.rect.y1; ++y)
    for (int x = b.rect.x0; x < b.rect.x1; ++x) {
      double s[3] = {0, 0, 0};
      for (int i = b.sample_begin; i < b.sample_end; ++i) {
        s[0] += std::sin(x * 0.37 + i * 1.3) + 1.0;
        s[1] += 1.0 / (1 + y + i);
        s[2] += (x * 31 + y * 17 + i * 7) % 11 / 10.0;
      }
      for (double v : s) t.pixels.push_back(float(v / b.samples()));
    }
  return t;
}

std::vector<float> render(const Partition& p, int w, int h, unsigned shuffle_seed) {
  Film film(w, h, 3, p.buckets);
  std::vector<Bucket> order = p.buckets;
  std::mt19937 rng(shuffle_seed);
  std::shuffle(order.begin(), order.end(), rng);
  for (auto& b : order) {
    EXPECT_FALSE(film.complete());
    film.add(fake_tile(b));
  }
  EXPECT_TRUE(film.complete());
  return film.pixels();
}

fs::path temp_dir() {
  auto d = fs::temp_directory_path() / ("film_test_" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(Film, TilesGiveTheSameBitsInAnyOrderAndSize) {
  Job j;
  j.width = 53, j.height = 29, j.spp = 8;
  j.bucket_size = 7;
  auto a = render(partition(j, {}), j.width, j.height, 1);
  j.bucket_size = 16;
  auto b = render(partition(j, {}), j.width, j.height, 2);
  j.bucket_size = 100;
  auto c = render(partition(j, {}), j.width, j.height, 3);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
}

TEST(Film, SampleRangesFoldInOrderWhateverTheArrivalOrder) {
  Job j;
  j.width = 20, j.height = 10, j.spp = 13;
  j.bucket = BucketKind::Samples;
  j.bucket_size = 3;
  Capabilities caps;
  caps.sample_ranges = true;
  auto p = partition(j, caps);
  auto first = render(p, j.width, j.height, 11);
  for (unsigned seed = 12; seed < 20; ++seed) EXPECT_EQ(render(p, j.width, j.height, seed), first);
  // And agree with whole-pixel tiles to float precision.
  j.bucket = BucketKind::Tiles;
  auto tiles = render(partition(j, {}), j.width, j.height, 5);
  for (size_t i = 0; i < tiles.size(); ++i)
    EXPECT_NEAR(first[i], tiles[i], 1e-5 * std::max(1.f, std::abs(tiles[i])));
}

TEST(Film, RejectsATileOfTheWrongSize) {
  Bucket b;
  b.rect = {0, 0, 4, 4};
  Film film(4, 4, 3, {b});
  Tile t = fake_tile(b);
  t.pixels.pop_back();
  EXPECT_THROW(film.add(t), Error);
}

TEST(Film, SrgbEncodingIsClampedAndMonotonic) {
  EXPECT_EQ(srgb_encode(-1.f), 0.f);
  EXPECT_EQ(srgb_encode(std::nanf("")), 0.f);
  EXPECT_EQ(srgb_encode(2.f), 1.f);
  EXPECT_NEAR(srgb_encode(0.5f), 0.735357f, 1e-5);
  float last = 0;
  for (float v = 0; v <= 1; v += 1.f / 4096) {
    EXPECT_GE(srgb_encode(v), last);
    last = srgb_encode(v);
  }
}

TEST(Film, WritesPngAndExrAndNeverLeavesAPartialFile) {
  auto dir = temp_dir();
  std::vector<float> px(6 * 4 * 3, 0.25f);
  write_image(dir / "a.exr", 6, 4, 3, px, 8);
  write_image(dir / "a.png", 6, 4, 3, px, 16);
  auto in = OIIO::ImageInput::open((dir / "a.exr").string());
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().format, OIIO::TypeDesc::FLOAT);
  std::vector<float> back(px.size());
  in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, back.data());
  EXPECT_EQ(back, px);
  in = OIIO::ImageInput::open((dir / "a.png").string());
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().format, OIIO::TypeDesc::UINT16);
  // Only the two images: no temporary files left behind.
  int files = 0;
  for (auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 2);
  fs::remove_all(dir);
}

TEST(Film, CheckOutputNamesTheProblem) {
  auto dir = temp_dir();
  try {
    check_output(dir / "x.jpq", "job.toml:3:1");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("job.toml:3:1"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("x.jpq"), std::string::npos);
  }
  { std::ofstream(dir / "file") << "x"; }
  EXPECT_THROW(check_output(dir / "file" / "y.png", "here"), Error);
  EXPECT_NO_THROW(check_output(dir / "new" / "sub" / "y.png", "here"));
  fs::remove_all(dir);
}
