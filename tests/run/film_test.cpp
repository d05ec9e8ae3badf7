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

// An RGB PNG is written with libpng, everything else by OpenImageIO: libpng's file holds the
// nearest integer to each value (halves away from zero, as OpenImageIO's SIMD conversion), and
// OpenImageIO's file the same. (OpenImageIO's scalar conversion of the values left over from
// its groups of four adds 0.5 and truncates instead: that differs for a float just below a
// half step, which the comparison leaves to the first rule.) At 8 and 16 bits, linear
// (sRGB-encoded here) and display-encoded, at every rounding boundary and beyond the range.
TEST(Film, PngWithoutOpenImageIOHoldsTheSameValues) {
  auto dir = temp_dir();
  std::vector<float> px;
  for (float max : {255.f, 65535.f})
    for (int k = 0; k <= 256; ++k)
      for (float edge : {float(k), k + 0.5f}) {
        const float v = edge / max;
        px.insert(px.end(), {std::nextafter(v, -1.f), v, std::nextafter(v, 2.f)});
      }
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-0.1f, 1.1f);
  for (int i = 0; i < 3000; ++i) px.push_back(u(rng));
  px.insert(px.end(), {-0.f, 1e-30f, -1e30f, 1e30f, std::nanf(""), INFINITY, -INFINITY, 1, 0});
  while (px.size() % (3 * 7)) px.push_back(std::nextafter(0.5f / 255, 0.f));
  const int w = 7, h = int(px.size() / (3 * 7));
  for (int bits : {8, 16})
    for (Encoding e : {Encoding::Linear, Encoding::Display}) {
      ASSERT_TRUE(writes_without_oiio(dir / "a.png", 3, e, nullptr));
      write_image(dir / "a.png", w, h, 3, px, bits, e);
      dispatcher_write_image_with_oiio(dir / "b.png", w, h, 3, px, bits, e, nullptr);
      std::vector<std::uint16_t> a(px.size()), b(px.size());
      for (auto [name, out] : {std::pair{"a.png", &a}, std::pair{"b.png", &b}}) {
        auto in = OIIO::ImageInput::open((dir / name).string());
        ASSERT_TRUE(in) << name;
        EXPECT_EQ(in->spec().format, bits == 16 ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8);
        EXPECT_EQ(in->spec().get_string_attribute("oiio:ColorSpace"), "sRGB") << name;
        ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT16, out->data()));
      }
      const float max = bits == 16 ? 65535.f : 255.f;
      const int unit = bits == 16 ? 1 : 257;  // read back as 16 bits
      int boundary = 0;
      for (size_t i = 0; i < px.size(); ++i) {
        const float v = e == Encoding::Linear ? srgb_encode(px[i]) : px[i];
        const float nearest = std::round(v * max);
        const int want = !(nearest > 0) ? 0 : int(std::min(nearest, max));
        ASSERT_EQ(a[i], want * unit) << bits << " bits, value " << px[i];
        const float truncated = v * max + 0.5f;
        if ((!(truncated > 0) ? 0 : int(std::min(truncated, max))) != want) {
          ++boundary;
          continue;
        }
        ASSERT_EQ(a[i], b[i]) << bits << " bits, value " << px[i];
      }
      EXPECT_LT(boundary, 40);
    }
  // Alpha, TIFF and EXR are OpenImageIO's.
  EXPECT_FALSE(writes_without_oiio(dir / "a.png", 4, Encoding::Linear, nullptr));
  EXPECT_FALSE(writes_without_oiio(dir / "a.tif", 3, Encoding::Linear, nullptr));
  EXPECT_FALSE(writes_without_oiio(dir / "a.exr", 3, Encoding::Linear, nullptr));
  const DisplayTransform filmic{};
  EXPECT_FALSE(writes_without_oiio(dir / "a.png", 3, Encoding::Linear, &filmic));
  EXPECT_TRUE(writes_without_oiio(dir / "a.PNG", 3, Encoding::Display, &filmic));
  fs::remove_all(dir);
}

// A PNG that libpng refuses (here no pixels) says which file and why, and leaves the good file
// that was there and no temporary.
TEST(Film, ARefusedPngIsNamedAndLeavesTheEarlierFile) {
  auto dir = temp_dir();
  { std::ofstream(dir / "keep.png") << "an earlier good image"; }
  try {
    write_image(dir / "keep.png", 0, 0, 3, {}, 8);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find((dir / "keep.png").string() + ": cannot encode the PNG: "),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("width"), std::string::npos) << what;
  }
  std::ifstream in(dir / "keep.png");
  std::string kept((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(kept, "an earlier good image");
  int files = 0;
  for (auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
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
