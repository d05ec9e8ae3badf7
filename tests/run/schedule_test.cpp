#include "dispatcher/run/schedule.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

using dispatcher::Schedule;

TEST(Schedule, EachRankHoldsPrefetchBuckets) {
  Schedule s(10, {1, 2}, 2);
  auto a = s.fill(1), b = s.fill(2);
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(a[0].bucket, 0);
  EXPECT_EQ(a[1].bucket, 1);
  EXPECT_EQ(b[0].bucket, 2);
  EXPECT_TRUE(s.fill(1).empty());  // already holds two
}

TEST(Schedule, FinishingRankGetsTheNextBucket) {
  Schedule s(5, {1, 2}, 1);
  s.fill(1);
  s.fill(2);
  EXPECT_TRUE(s.complete(1, 0).accepted);
  auto next = s.fill(1);
  ASSERT_EQ(next.size(), 1u);
  EXPECT_EQ(next[0].bucket, 2);
}

TEST(Schedule, IdleRankTakesAQueuedBucketAtTheTail) {
  Schedule s(3, {1, 2}, 2);
  s.fill(1);  // 0, 1
  s.fill(2);  // 2
  s.complete(2, 2);
  auto steal = s.fill(2);
  ASSERT_EQ(steal.size(), 1u);
  EXPECT_EQ(steal[0].bucket, 1);       // the one rank 1 has not started
  EXPECT_EQ(steal[0].revoke_from, 1);
  EXPECT_EQ(s.held(1).size(), 1u);
  // The revoke raced: rank 1 rendered it anyway, and its copy arrives first.
  auto c = s.complete(1, 1);
  EXPECT_TRUE(c.accepted);
  EXPECT_EQ(c.revoke_ranks, std::vector<int>{2});
  EXPECT_FALSE(s.complete(2, 1).accepted);  // the duplicate
  EXPECT_TRUE(s.complete(1, 0).accepted);
  EXPECT_TRUE(s.finished());
}

TEST(Schedule, NoStealingFromARankThatOnlyRendersOne) {
  Schedule s(3, {1, 2}, 2);
  s.fill(1);  // 0, 1
  s.fill(2);  // 2
  s.complete(2, 2);
  ASSERT_EQ(s.fill(2).size(), 1u);  // takes 1 from rank 1
  s.complete(2, 1);
  EXPECT_TRUE(s.fill(2).empty());   // rank 1 holds only the bucket it is rendering
  EXPECT_EQ(s.held(1).size(), 1u);
}

TEST(Schedule, FailedBucketIsRetriedThenGivesUp) {
  Schedule s(2, {1}, 1, 2);
  auto o = s.fill(1);
  ASSERT_EQ(o[0].bucket, 0);
  EXPECT_TRUE(s.fail(1, 0));
  o = s.fill(1);
  ASSERT_EQ(o[0].bucket, 0);  // retried first
  EXPECT_EQ(s.attempts(0), 2);
  EXPECT_FALSE(s.fail(1, 0));  // out of attempts
}

TEST(Schedule, LostRankReturnsItsBucketsInOrder) {
  Schedule s(6, {1, 2}, 3);
  s.fill(1);  // 0 1 2
  s.fill(2);  // 3 4 5
  s.complete(1, 0);
  s.remove_rank(1);
  auto o = s.fill(2);
  EXPECT_TRUE(o.empty());  // rank 2 is full
  s.complete(2, 3);
  o = s.fill(2);
  ASSERT_EQ(o.size(), 1u);
  EXPECT_EQ(o[0].bucket, 1);
}

// Random completion orders and random stealing races: every bucket is accepted exactly once.
TEST(Schedule, RandomRunsAcceptEveryBucketOnce) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    int n = 1 + int(rng() % 40), ranks = 1 + int(rng() % 5), k = 1 + int(rng() % 3);
    std::vector<int> ids;
    for (int r = 1; r <= ranks; ++r) ids.push_back(r);
    Schedule s(n, ids, k);
    std::vector<std::pair<int, int>> inflight;  // (rank, bucket) as the ranks see them
    for (int r : ids)
      for (auto& o : s.fill(r)) inflight.push_back({o.rank, o.bucket});
    std::multiset<int> accepted;
    for (int steps = 0; !s.finished() && steps < 10000; ++steps) {
      ASSERT_FALSE(inflight.empty());
      size_t i = rng() % inflight.size();
      auto [rank, bucket] = inflight[i];
      inflight.erase(inflight.begin() + long(i));
      if (s.complete(rank, bucket).accepted) accepted.insert(bucket);
      for (int r : ids)
        for (auto& o : s.fill(r)) inflight.push_back({o.rank, o.bucket});
    }
    ASSERT_TRUE(s.finished());
    ASSERT_EQ(accepted.size(), size_t(n));
    for (int b = 0; b < n; ++b) ASSERT_EQ(accepted.count(b), 1u);
  }
}

TEST(Schedule, RetryGoesToAnotherRankWhenThereIsOne) {
  Schedule s(2, {1, 2}, 1, 3);
  s.fill(1);  // 0
  s.fill(2);  // 1
  EXPECT_TRUE(s.fail(1, 0));
  EXPECT_TRUE(s.fill(1).empty());  // rank 1 does not get bucket 0 back...
  s.complete(2, 1);
  auto o = s.fill(2);              // ...rank 2 does
  ASSERT_EQ(o.size(), 1u);
  EXPECT_EQ(o[0].bucket, 0);
  EXPECT_TRUE(s.fail(2, 0));       // failed on every rank: anyone may take it
  EXPECT_EQ(s.fill(1).size(), 1u);
  EXPECT_FALSE(s.fail(1, 0));      // third attempt failed: give up
}
