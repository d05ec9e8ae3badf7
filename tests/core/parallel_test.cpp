#include "dispatcher/core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

using dispatcher::parallel_for;

TEST(ParallelFor, CallsEveryIndexOnceWithAThreadInRange) {
  for (int threads : {1, 2, 3, 8, 100}) {
    const long long count = 37;
    std::vector<std::atomic<int>> calls(count);
    std::atomic<bool> thread_in_range{true};
    parallel_for(count, threads, [&](long long i, int thread) {
      ++calls[static_cast<std::size_t>(i)];
      if (thread < 0 || thread >= threads || thread >= count) thread_in_range = false;
    });
    for (auto& c : calls) EXPECT_EQ(c.load(), 1) << threads << " threads";
    EXPECT_TRUE(thread_in_range) << threads << " threads";
  }
}

TEST(ParallelFor, PerThreadSlotsAreNeverShared) {
  const int threads = 4;
  std::vector<std::atomic<int>> busy(threads);
  std::atomic<bool> shared{false};
  parallel_for(200, threads, [&](long long, int thread) {
    if (++busy[static_cast<std::size_t>(thread)] != 1) shared = true;
    --busy[static_cast<std::size_t>(thread)];
  });
  EXPECT_FALSE(shared);
}

TEST(ParallelFor, NothingToDoCallsNothing) {
  bool called = false;
  parallel_for(0, 4, [&](long long, int) { called = true; });
  parallel_for(-3, 4, [&](long long, int) { called = true; });
  EXPECT_FALSE(called);
}

TEST(ParallelFor, NoThreadsMeansTheCallingOne) {
  long long sum = 0;  // no atomics needed: one thread
  parallel_for(10, 0, [&](long long i, int thread) {
    EXPECT_EQ(thread, 0);
    sum += i;
  });
  EXPECT_EQ(sum, 45);
}

TEST(ParallelFor, AnExceptionIsRethrownAndStopsTheHandingOut) {
  for (int threads : {1, 3}) {
    std::atomic<int> calls{0};
    EXPECT_THROW(parallel_for(1000, threads,
                              [&](long long i, int) {
                                ++calls;
                                if (i == 5) throw std::runtime_error("index 5");
                              }),
                 std::runtime_error);
    if (threads == 1) {
      EXPECT_EQ(calls.load(), 6);  // indices 0 to 5, then no more
    }
  }
}
