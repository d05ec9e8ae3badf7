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
  EXPECT_EQ(steal[0].bucket, 1);  // the one rank 1 has not started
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

// An engine that starts every bucket a rank holds (POV-Ray) keeps them: taking one away at the
// tail would throw away its work.
TEST(Schedule, NoTakingAQueuedBucketTheEngineHasStarted) {
  dispatcher::ScheduleOptions o;
  o.take_queued = false;
  Schedule s(3, {1, 2}, 2, 3, o);
  s.fill(1);  // 0, 1: both rendering
  s.fill(2);  // 2
  s.complete(2, 2);
  EXPECT_TRUE(s.fill(2).empty());
  EXPECT_EQ(s.held(1).size(), 2u);
  EXPECT_TRUE(s.complete(1, 1).accepted);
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
  EXPECT_TRUE(s.fill(2).empty());  // rank 1 holds only the bucket it is rendering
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
  auto o = s.fill(2);  // ...rank 2 does
  ASSERT_EQ(o.size(), 1u);
  EXPECT_EQ(o[0].bucket, 0);
  EXPECT_TRUE(s.fail(2, 0));  // failed on every rank: anyone may take it
  EXPECT_EQ(s.fill(1).size(), 1u);
  EXPECT_FALSE(s.fail(1, 0));  // third attempt failed: give up
}

using dispatcher::ScheduleOptions;
using dispatcher::SchedulePolicy;

TEST(SchedulePolicies, NamesRoundTrip) {
  for (auto p : {SchedulePolicy::Sequential, SchedulePolicy::Cost, SchedulePolicy::Split,
                 SchedulePolicy::Duplicate}) {
    SchedulePolicy q = SchedulePolicy::Sequential;
    ASSERT_TRUE(dispatcher::parse_policy(dispatcher::to_string(p), q));
    EXPECT_EQ(p, q);
  }
  SchedulePolicy q;
  EXPECT_FALSE(dispatcher::parse_policy("fastest", q));
}

TEST(SchedulePolicies, CostOrderIsMostExpensiveFirstWithinEachFrame) {
  ScheduleOptions o;
  o.policy = SchedulePolicy::Cost;
  o.cost = {1, 5, 3, 9, 2, 7};
  o.group = {0, 0, 0, 1, 1, 1};  // two frames of three buckets
  Schedule s(6, {1}, 1, 3, o);
  std::vector<int> order;
  while (!s.finished()) {
    auto f = s.fill(1);
    ASSERT_EQ(f.size(), 1u);
    order.push_back(f[0].bucket);
    s.complete(1, f[0].bucket);
  }
  EXPECT_EQ(order, (std::vector<int>{1, 2, 0, 3, 5, 4}));
}

TEST(SchedulePolicies, ALaterFrameIsOrderedByWhatTheFrameBeforeMeasured) {
  ScheduleOptions o;
  o.policy = SchedulePolicy::Cost;
  o.group = {0, 0, 1, 1};
  Schedule s(4, {1}, 1, 3, o);
  auto f = s.fill(1);
  ASSERT_EQ(f[0].bucket, 0);
  s.predict(2, 1.0);  // bucket 0's tile was cheap...
  s.complete(1, 0);
  f = s.fill(1);
  ASSERT_EQ(f[0].bucket, 1);
  s.predict(3, 4.0);  // ...bucket 1's expensive
  s.complete(1, 1);
  f = s.fill(1);
  EXPECT_EQ(f[0].bucket, 3);
}

TEST(SchedulePolicies, SplitCutsThePendingBucketsOnceAtTheTail) {
  ScheduleOptions o;
  o.policy = SchedulePolicy::Split;
  std::vector<std::pair<int, int>> asked;  // (bucket, first part id)
  o.split = [&](int b, int first) {
    asked.push_back({b, first});
    return std::vector<double>{1, 3, 2};
  };
  Schedule s(4, {1, 2, 3}, 1, 3, o);
  EXPECT_EQ(s.fill(1)[0].bucket, 0);
  // Rank 2's fill leaves 2 pending, fewer than the ranks hold (3 x 1): they are cut.
  EXPECT_EQ(s.fill(2)[0].bucket, 1);
  ASSERT_EQ(asked.size(), 2u);
  EXPECT_EQ(asked[0], std::make_pair(2, 4));
  EXPECT_EQ(asked[1], std::make_pair(3, 7));
  EXPECT_EQ(s.bucket_count(), 10);
  EXPECT_EQ(s.parent(5), 2);
  s.complete(1, 0);
  std::vector<int> given;
  int whole_done = 0;
  for (int rank = 1; !s.finished(); rank = 3 - rank) {
    for (auto& f : s.fill(rank)) given.push_back(f.bucket);
    if (s.held(rank).empty()) continue;
    auto c = s.complete(rank, s.held(rank).front());
    if (c.whole == 2 || c.whole == 3) ++whole_done;
  }
  EXPECT_EQ(whole_done, 2);  // each cut bucket completes once, with its last part
  // Rank 2, whose speed is not measured yet (the clock never moves here), first takes the
  // cheapest part, 7; then the parts go most expensive first within each bucket: 5 (3), 6 (2),
  // 4 (1); then 9 (2), 8 (1).
  std::erase(given, 1);
  EXPECT_EQ(given, (std::vector<int>{7, 5, 6, 4, 9, 8}));
  EXPECT_TRUE(s.done(2) && s.done(3));
}

TEST(SchedulePolicies, AnIdleRankRendersTheStragglersBucketAgainAndTheFirstResultWins) {
  ScheduleOptions o;
  o.policy = SchedulePolicy::Duplicate;
  Schedule s(3, {1, 2}, 1, 3, o);
  s.set_time(0);
  EXPECT_EQ(s.fill(1)[0].bucket, 0);
  EXPECT_EQ(s.fill(2)[0].bucket, 1);
  s.set_time(1);  // rank 1 does a bucket a second
  s.complete(1, 0);
  EXPECT_EQ(s.fill(1)[0].bucket, 2);
  s.set_time(2);
  s.complete(1, 2);
  // Rank 2 has had bucket 1 for 2 s; rank 1 would take 1 s: it renders it again.
  auto d = s.fill(1);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].bucket, 1);
  EXPECT_EQ(d[0].revoke_from, -1);  // rank 2 goes on: its copy is dropped if it comes second
  EXPECT_EQ(s.holders(1).size(), 2u);
  EXPECT_EQ(s.attempts(1), 2);
  EXPECT_TRUE(s.fill(2).empty());  // busy with its own copy
  s.set_time(3);
  auto c = s.complete(1, 1);
  EXPECT_TRUE(c.accepted);
  EXPECT_EQ(c.revoke_ranks, std::vector<int>{2});
  EXPECT_FALSE(s.complete(2, 1).accepted);
  EXPECT_TRUE(s.finished());
}

TEST(SchedulePolicies, AFasterRankTakesAnotherCopyFromASlowerOneThatDuplicatedFirst) {
  ScheduleOptions o;
  o.policy = SchedulePolicy::Duplicate;
  Schedule s(5, {1, 2, 3}, 1, 5, o);
  s.set_time(0);
  s.fill(1), s.fill(2);
  EXPECT_EQ(s.fill(3)[0].bucket, 2);  // rank 3 never reports: its speed stays unknown
  s.set_time(1);                      // rank 1: a bucket a second
  s.complete(1, 0);
  EXPECT_EQ(s.fill(1)[0].bucket, 3);
  s.set_time(2);
  s.complete(1, 3);
  EXPECT_EQ(s.fill(1)[0].bucket, 4);
  s.set_time(3);  // rank 2: 3 s a bucket; nothing is pending
  s.complete(2, 1);
  auto second = s.fill(2);  // done at 6, sooner than rank 3 (unknown): a copy
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].bucket, 2);
  s.complete(1, 4);
  auto third = s.fill(1);  // done at 4, sooner than rank 2's copy: another
  ASSERT_EQ(third.size(), 1u);
  EXPECT_EQ(third[0].bucket, 2);
  EXPECT_EQ(s.holders(2).size(), 3u);
  EXPECT_EQ(s.attempts(2), 3);
  s.set_time(4);
  auto c = s.complete(1, 2);
  EXPECT_TRUE(c.accepted);
  EXPECT_EQ(c.revoke_ranks, (std::vector<int>{3, 2}));
  EXPECT_FALSE(s.complete(2, 2).accepted);
  EXPECT_TRUE(s.finished());
}

TEST(SchedulePolicies, NoDuplicateWhenTheIdleRankWouldNotFinishSooner) {
  ScheduleOptions o;
  o.policy = SchedulePolicy::Duplicate;
  Schedule s(3, {1, 2}, 1, 3, o);
  s.set_time(0);
  s.fill(1), s.fill(2);
  s.set_time(1);  // rank 1: a bucket a second
  s.complete(1, 0);
  EXPECT_EQ(s.fill(1)[0].bucket, 2);
  s.set_time(8);  // rank 2: 8 s a bucket
  s.complete(2, 1);
  // Rank 1 is overdue with bucket 2 (started at 1): assumed half done, so done at 15; rank 2
  // would need 8 s, done at 16: no copy.
  EXPECT_TRUE(s.fill(2).empty());
  EXPECT_EQ(s.holders(2).size(), 1u);
}

// Every policy, random completion orders and races: every bucket of the partition completes
// exactly once, parts included.
TEST(SchedulePolicies, RandomRunsCompleteEveryBucketOnce) {
  std::mt19937 rng(11);
  for (auto policy : {SchedulePolicy::Cost, SchedulePolicy::Split, SchedulePolicy::Duplicate})
    for (int trial = 0; trial < 100; ++trial) {
      int n = 1 + int(rng() % 30), ranks = 1 + int(rng() % 5), k = 1 + int(rng() % 3);
      std::vector<int> ids;
      for (int r = 1; r <= ranks; ++r) ids.push_back(r);
      ScheduleOptions o;
      o.policy = policy;
      for (int b = 0; b < n; ++b) o.cost.push_back(1 + rng() % 7);
      o.split = [&](int b, int) {
        return b % 3 ? std::vector<double>{1, 1} : std::vector<double>{};
      };
      Schedule s(n, ids, k, 3, o);
      std::vector<std::pair<int, int>> inflight;
      double now = 0;
      for (int r : ids)
        for (auto& f : s.fill(r)) inflight.push_back({f.rank, f.bucket});
      std::multiset<int> whole;
      for (int steps = 0; !s.finished() && steps < 10000; ++steps) {
        ASSERT_FALSE(inflight.empty());
        size_t i = rng() % inflight.size();
        auto [rank, bucket] = inflight[i];
        inflight.erase(inflight.begin() + long(i));
        s.set_time(now += 0.1 + (rng() % 10) * 0.1);
        auto c = s.complete(rank, bucket);
        if (c.whole >= 0) whole.insert(c.whole);
        for (int r : ids)
          for (auto& f : s.fill(r)) inflight.push_back({f.rank, f.bucket});
      }
      ASSERT_TRUE(s.finished());
      ASSERT_EQ(whole.size(), size_t(n));
      for (int b = 0; b < n; ++b) ASSERT_EQ(whole.count(b), 1u);
    }
}

// The cost-ordered policies fit buckets to measured speeds: a rank ten times slower than the
// other does not take a bucket it would finish long after the fast rank could, and waits
// (parked); the fast rank renders the rest.
TEST(SchedulePolicies, ASlowRankLeavesTheTailToTheFastOne) {
  ScheduleOptions o;
  o.policy = SchedulePolicy::Cost;
  o.cost = {1, 1, 10, 1, 1};
  o.group = {0, 0, 1, 1, 1};  // frame 1's costly bucket goes first in its frame
  Schedule s(5, {1, 2}, 1, 3, o);
  s.set_time(0);
  ASSERT_EQ(s.fill(1)[0].bucket, 0);
  ASSERT_EQ(s.fill(2)[0].bucket, 1);
  s.set_time(1);  // rank 1: a cost of 1 a second
  s.complete(1, 0);
  ASSERT_EQ(s.fill(1)[0].bucket, 2);  // the costly one, to the fast rank
  s.set_time(10);                     // rank 2: 0.1 a second
  s.complete(2, 1);
  // Rank 1 is 9/10 through bucket 2; rank 2 would need 10 s for bucket 3 or 4: it waits.
  EXPECT_TRUE(s.fill(2).empty());
  EXPECT_TRUE(s.fill_hungry().empty());
  s.set_time(11);
  s.complete(1, 2);
  ASSERT_EQ(s.fill(1)[0].bucket, 3);
  EXPECT_TRUE(s.fill_hungry().empty());  // still better left to rank 1
  s.set_time(12);
  s.complete(1, 3);
  // The last bucket: rank 1 takes it; when rank 1 is the only one busy, rank 2 still waits.
  ASSERT_EQ(s.fill(1)[0].bucket, 4);
  EXPECT_TRUE(s.fill_hungry().empty());
  s.set_time(13);
  s.complete(1, 4);
  EXPECT_TRUE(s.finished());
}

// Whatever the speeds, the job never stalls: the last busy rank always takes a bucket, and a
// parked rank is offered work again.
TEST(SchedulePolicies, FittingToSpeedsNeverStalls) {
  std::mt19937 rng(5);
  for (auto policy : {SchedulePolicy::Cost, SchedulePolicy::Split, SchedulePolicy::Duplicate})
    for (int trial = 0; trial < 100; ++trial) {
      const int n = 1 + int(rng() % 40), ranks = 1 + int(rng() % 6), k = 1 + int(rng() % 3);
      std::vector<int> ids;
      std::vector<double> speed(size_t(ranks) + 1);
      for (int r = 1; r <= ranks; ++r) ids.push_back(r), speed[r] = 0.05 + (rng() % 100) / 20.0;
      ScheduleOptions o;
      o.policy = policy;
      for (int b = 0; b < n; ++b) o.cost.push_back(0.5 + rng() % 20);
      o.split = [](int, int) { return std::vector<double>{1, 2}; };
      Schedule s(n, ids, k, 3, o);
      // An event-driven run: each rank renders the front of its queue at its speed.
      std::vector<int> current(size_t(ranks) + 1, -1);
      std::vector<double> ends(size_t(ranks) + 1, 0);
      double now = 0;
      auto start = [&] {
        for (int r : ids) {
          const auto& q = s.held(r);
          if (current[r] >= 0 && std::find(q.begin(), q.end(), current[r]) == q.end())
            current[r] = -1;  // dropped: another copy won
          if (current[r] < 0 && !q.empty()) {
            current[r] = q.front();
            ends[r] = now + (q.front() < n ? o.cost[q.front()] : 1.5) / speed[r];
          }
        }
      };
      s.set_time(now);
      for (int r : ids) s.fill(r);
      start();
      for (int steps = 0; !s.finished(); ++steps) {
        ASSERT_LT(steps, 100000);
        int next = -1;
        for (int r : ids)
          if (current[r] >= 0 && (next < 0 || ends[r] < ends[next])) next = r;
        ASSERT_GE(next, 0) << "nothing in flight with buckets left: stalled";
        now = ends[next];
        s.set_time(now);
        s.complete(next, current[next]);
        current[next] = -1;
        s.fill(next);
        s.fill_hungry();
        start();
      }
    }
}
