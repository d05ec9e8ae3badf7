#include "dispatcher/run/partition.h"

#include <gtest/gtest.h>

using namespace dispatcher;

namespace {
Job job(int w, int h) {
  Job j;
  j.engine = "builtin";
  j.width = w, j.height = h;
  return j;
}
long long covered(const Partition& p) {
  long long a = 0;
  for (auto& b : p.buckets) a += b.rect.area();
  return a;
}
}  // namespace

TEST(Partition, TilesCoverTheFrameOnceWithSmallerEdgeTiles) {
  Job j = job(100, 70);
  j.bucket_size = 37;
  auto p = partition(j, {});
  EXPECT_EQ(p.buckets.size(), 3u * 2u);
  EXPECT_EQ(covered(p), 100 * 70);
  EXPECT_EQ(p.buckets.back().rect, (Rect{74, 37, 100, 70}));
  for (size_t i = 0; i < p.buckets.size(); ++i) EXPECT_EQ(p.buckets[i].id, int(i));
}

TEST(Partition, BucketLargerThanTheFrameIsOneTile) {
  Job j = job(20, 10);
  j.bucket_size = 500;
  auto p = partition(j, {});
  ASSERT_EQ(p.buckets.size(), 1u);
  EXPECT_EQ(p.buckets[0].rect, (Rect{0, 0, 20, 10}));
}

TEST(Partition, TilesSnapToTheEngineGrid) {
  Job j = job(100, 100);
  j.bucket_size = 40;
  Capabilities caps;
  caps.block_grid = 32;
  auto p = partition(j, caps);
  EXPECT_EQ(p.tile_size, 64);
  for (auto& b : p.buckets) {
    EXPECT_EQ(b.rect.x0 % 32, 0);
    EXPECT_EQ(b.rect.y0 % 32, 0);
  }
}

TEST(Partition, SampleRangesSplitTheSamples) {
  Job j = job(8, 8);
  j.bucket = BucketKind::Samples;
  j.spp = 10;
  j.bucket_size = 4;
  j.frames = {3, 4};
  Capabilities caps;
  caps.sample_ranges = true;
  auto p = partition(j, caps);
  ASSERT_EQ(p.buckets.size(), 6u);
  EXPECT_EQ(p.buckets[2].sample_begin, 8);
  EXPECT_EQ(p.buckets[2].sample_end, 10);
  EXPECT_EQ(p.buckets[3].frame, 4);
}

TEST(Partition, SampleRangesNeedAnEngineThatCanOffsetSamples) {
  Job j = job(8, 8);
  j.bucket = BucketKind::Samples;
  EXPECT_THROW(partition(j, {}), Error);
}

TEST(Partition, FramesAreOneBucketEachByDefault) {
  Job j = job(64, 48);
  j.bucket = BucketKind::Frames;
  j.frames = {1, 2, 3};
  auto p = partition(j, {});
  ASSERT_EQ(p.buckets.size(), 3u);
  EXPECT_EQ(p.buckets[1].rect, (Rect{0, 0, 64, 48}));
  EXPECT_EQ(p.buckets[2].frame, 3);
}
