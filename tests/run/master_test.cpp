// The master without mpirun: driven through the simulated link (virtual ranks, a fake engine,
// a virtual clock).
#include "dispatcher/run/master.h"

#include "dispatcher/simulate/simulated_link.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

using namespace dispatcher;
namespace fs = std::filesystem;

namespace {

// A deterministic stand-in for an engine: the mean of samples [a, b) of each pixel.
Tile fake_tile(const Bucket& b) {
  Tile t;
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

SimulatedRank sim(int rank, double speed) {
  SimulatedRank r;
  r.rank = rank, r.speed = speed;
  return r;
}

struct Fixture {
  fs::path dir = fs::temp_directory_path() / ("master_test_" + std::to_string(getpid()));
  Job job;
  Partition part;
  Fixture(BucketKind kind = BucketKind::Tiles, int size = 8) {
    fs::create_directories(dir);
    job.width = 40, job.height = 24, job.spp = 16;
    job.bucket = kind, job.bucket_size = size;
    job.output = dir / "out.exr";
    Capabilities caps;
    caps.sample_ranges = true;
    part = partition(job, caps);
  }
  ~Fixture() { fs::remove_all(dir); }
  std::vector<SimulatedRank> ranks(int n, double slow_last = 1) {
    std::vector<SimulatedRank> r;
    for (int i = 1; i <= n; ++i) r.push_back(sim(i, i == n ? slow_last : 1.0));
    return r;
  }
  std::vector<float> image() const {
    auto in = OIIO::ImageInput::open(job.output.string());
    std::vector<float> px(size_t(job.width) * job.height * 3);
    in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, px.data());
    return px;
  }
};

RunReport run(Fixture& f, std::vector<SimulatedRank> ranks, SimulatedLink::Render render = {},
              double cost = 1) {
  VirtualClock clock;
  SimulatedLink link(
      std::move(ranks), {}, [cost](const Bucket&) { return cost; }, clock,
      render ? render : [](const Bucket& b, int) { return fake_tile(b); });
  MasterOptions options;
  options.progress = false;
  return run_master(f.job, f.part, link, clock, options);
}

}  // namespace

TEST(Master, EveryBucketOnceWhateverTheRanks) {
  Fixture one, many;
  run(one, one.ranks(1));
  auto r = run(many, many.ranks(5, 0.2));
  EXPECT_EQ(one.image(), many.image());
  std::set<int> ranks;
  for (auto& b : r.buckets) ranks.insert(b.rank);
  EXPECT_EQ(ranks.size(), 5u);
  EXPECT_EQ(r.workers.size(), 5u);
}

TEST(Master, SampleRangesFoldInOrderWhateverArrivesFirst) {
  Fixture ref(BucketKind::Samples, 2), mixed(BucketKind::Samples, 2);
  run(ref, ref.ranks(1));
  // Speeds that make later sample ranges arrive before earlier ones.
  run(mixed, {sim(1, 0.1), sim(2, 1.0), sim(3, 3.0)});
  EXPECT_EQ(ref.image(), mixed.image());
}

TEST(Master, AFailedBucketIsRetriedOnAnotherRank) {
  Fixture ref, f;
  run(ref, ref.ranks(1));
  int failed_on = -1;
  auto r = run(f, f.ranks(3), [&](const Bucket& b, int rank) {
    if (b.id == 2 && failed_on < 0) {
      failed_on = rank;
      throw Error("engine crashed");
    }
    return fake_tile(b);
  });
  EXPECT_EQ(ref.image(), f.image());
  EXPECT_EQ(r.buckets[2].attempts, 2);
  EXPECT_NE(r.buckets[2].rank, failed_on);
}

TEST(Master, ABucketThatFailsEverywhereEndsTheJobNamingIt) {
  Fixture f;
  try {
    run(f, f.ranks(2), [](const Bucket& b, int) {
      if (b.id == 4) throw Error("engine crashed");
      return fake_tile(b);
    });
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bucket 4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("3 times"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(f.job.output));
}

TEST(Master, AFatalErrorStopsAtOnce) {
  Fixture f;
  EXPECT_THROW(run(f, f.ranks(2), [](const Bucket&, int) -> Tile { throw FatalError("parse"); }),
               Error);
}

TEST(Master, AFailedHelloStopsTheJobBeforeAnyBucket) {
  Fixture f;
  auto ranks = f.ranks(3);
  ranks[1].hello_ok = false;
  ranks[1].hello_error = "scene.pov:3:1: unknown keyword";
  int rendered = 0;
  try {
    run(f, ranks, [&](const Bucket& b, int) {
      ++rendered;
      return fake_tile(b);
    });
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "rank 2 on host sim: scene.pov:3:1: unknown keyword");
  }
  EXPECT_EQ(rendered, 0);
}

TEST(Master, ASlowRanksQueuedBucketIsRevokedAndItsLateDuplicateIgnored) {
  Fixture ref, f;
  f.job.prefetch = 3;
  run(ref, ref.ranks(1));
  auto r = run(f, f.ranks(3, 0.05));
  EXPECT_EQ(ref.image(), f.image());
  int on_slow = 0;
  for (auto& b : r.buckets) on_slow += b.rank == 3;
  EXPECT_LT(on_slow, 3);  // it held 3 at the start; the fast ranks took the queued ones
}

TEST(Master, AResultThatDoesNotFitItsBucketIsAnError) {
  Fixture f;
  EXPECT_THROW(run(f, f.ranks(1),
                   [](const Bucket& b, int) {
                     Tile t = fake_tile(b);
                     t.pixels.pop_back();
                     return t;
                   }),
               Error);
  EXPECT_FALSE(fs::exists(f.job.output));
}

// The schedules change the order and the tail, never the pixels: a slow rank, buckets of
// unequal cost, each policy; the same image bit for bit, and the tail as the policy says.
TEST(Master, EveryScheduleGivesTheSameImage) {
  std::vector<float> first;
  for (auto policy : {SchedulePolicy::Sequential, SchedulePolicy::Cost, SchedulePolicy::Split,
                      SchedulePolicy::Duplicate}) {
    Fixture f(BucketKind::Tiles, 16);
    f.job.schedule = policy;
    VirtualClock clock;
    auto cost = [](const Bucket& b) { return 1e-3 * double(b.rect.area()) * (1 + b.rect.x0 % 3); };
    SimulatedLink link(f.ranks(3, 0.1), {}, cost, clock,
                       [](const Bucket& b, int) { return fake_tile(b); });
    MasterOptions options;
    options.progress = false;
    RunReport rep = run_master(f.job, f.part, link, clock, options);
    const std::vector<float> img = f.image();
    if (first.empty()) first = img;
    EXPECT_TRUE(img == first) << to_string(policy) << " gives another image";
    int cut = 0, again = 0;
    for (auto& b : rep.buckets) cut += b.parts > 0, again += b.attempts > 1;
    EXPECT_EQ(cut > 0, policy == SchedulePolicy::Split) << to_string(policy);
    if (policy == SchedulePolicy::Duplicate) EXPECT_GT(again, 0);
    if (policy == SchedulePolicy::Split) {
      std::size_t whole = 0;
      for (auto& b : rep.buckets) whole += b.part_of < 0;
      EXPECT_EQ(whole, f.part.buckets.size());
    }
  }
}
