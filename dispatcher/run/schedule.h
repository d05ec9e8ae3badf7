// Which bucket goes to which rank next. Pure logic, no MPI: the same code runs under mpirun,
// in single-process renders, in unit tests and (later) in a simulator of large clusters.
//
// Pull-based, as in the paper: a rank that finishes a bucket gets the next one. Each rank holds
// up to `prefetch` buckets (the one it renders and the ones queued behind it), so it never waits
// for a round trip. At the tail, when nothing is pending, an idle rank takes over a bucket that
// another rank holds but has not started (the master revokes it there).
#pragma once

#include <deque>
#include <map>
#include <vector>

namespace dispatcher {

class Schedule {
public:
  Schedule(int bucket_count, const std::vector<int>& ranks, int prefetch, int max_attempts = 3);

  struct Order {
    int bucket;
    int rank;
    int revoke_from = -1;  // >= 0: this rank held the bucket and must drop it
  };
  // Buckets to send to `rank` now.
  std::vector<Order> fill(int rank);

  struct Completion {
    bool accepted = false;          // false: a duplicate of a bucket already done
    std::vector<int> revoke_ranks;  // other ranks still holding the bucket: tell them to drop it
  };
  Completion complete(int rank, int bucket);

  // The bucket failed on `rank`. True: it goes back to the front of the queue (to be given to
  // another rank where there is one); false: it has used all its attempts.
  bool fail(int rank, int bucket);

  // A rank is gone: what it held goes back to the front of the queue, in bucket order.
  void remove_rank(int rank);

  bool finished() const { return done_count_ == int(done_.size()); }
  int done_count() const { return done_count_; }
  int bucket_count() const { return int(done_.size()); }
  int attempts(int bucket) const { return attempts_[bucket]; }
  const std::deque<int>& held(int rank) const { return held_.at(rank); }
  const std::vector<int>& ranks() const { return ranks_; }

private:
  // The first pending bucket for `rank`: one that has not failed there, where possible.
  std::deque<int>::iterator next_for(int rank);
  std::vector<int> ranks_;
  int prefetch_, max_attempts_;
  std::deque<int> pending_;
  std::map<int, std::deque<int>> held_;
  std::vector<bool> done_;
  std::vector<int> attempts_;
  std::map<int, std::vector<int>> failed_on_;  // bucket -> ranks it failed on
  int done_count_ = 0;
};

}  // namespace dispatcher
