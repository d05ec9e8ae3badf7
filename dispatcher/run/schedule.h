// Which bucket goes to which rank next. Pure logic, no MPI, no clock: the same code runs under
// mpirun, in single-process renders, in unit tests and in the simulator of large clusters.
//
// Pull-based, as in the paper: a rank that finishes a bucket gets the next one. Each rank holds
// up to `prefetch` buckets (the one it renders and the ones queued behind it), so it never waits
// for a round trip. At the tail, when nothing is pending, an idle rank takes over a bucket that
// another rank holds but has not started (the master revokes it there).
//
// Every event costs O(prefetch + log ranks): no call walks all ranks or all queues, so the
// master stays fast at 10^4 simulated ranks.
#pragma once

#include <deque>
#include <set>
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
  // Buckets to send to every rank with room for more, while buckets are pending (after a
  // failure or a lost rank put some back).
  std::vector<Order> fill_hungry();

  struct Completion {
    bool accepted = false;          // false: a duplicate of a bucket already done
    std::vector<int> revoke_ranks;  // other ranks still holding the bucket: tell them to drop it
  };
  Completion complete(int rank, int bucket);

  // The bucket failed on `rank`. True: it goes back to the front of the queue (to be given to
  // another rank where there is one); false: it has used all its attempts.
  bool fail(int rank, int bucket);

  // A rank is gone (lost, or blocklisted): what it held goes back to the front of the queue, in
  // bucket order, and it gets nothing more. Returns what it held.
  std::vector<int> remove_rank(int rank);

  bool finished() const { return done_count_ == int(done_.size()); }
  int done_count() const { return done_count_; }
  int bucket_count() const { return int(done_.size()); }
  int attempts(int bucket) const { return attempts_[bucket]; }
  bool done(int bucket) const { return done_[bucket]; }
  const std::deque<int>& held(int rank) const;
  const std::vector<int>& holders(int bucket) const { return holders_[bucket]; }
  bool active(int rank) const { return rank >= 0 && rank < int(active_.size()) && active_[rank]; }
  int active_count() const { return active_count_; }
  // Marks `bucket` done without a rank (its result came from elsewhere: a journal).
  void mark_done(int bucket);

private:
  // The first pending bucket for `rank`: one that has not failed there, where possible.
  std::deque<int>::iterator next_for(int rank);
  void hold(int rank, int bucket);
  void release(int rank, int bucket);
  void counted(int rank, int before);  // re-files `rank` after its held count changed

  int prefetch_, max_attempts_;
  std::deque<int> pending_;
  std::vector<std::deque<int>> held_;            // by rank id
  std::vector<char> active_;                     // by rank id
  int active_count_ = 0;
  std::vector<std::set<int>> by_count_;          // ranks holding exactly k buckets
  std::vector<std::vector<int>> holders_;        // by bucket: ranks holding it
  std::vector<std::vector<int>> failed_on_;      // by bucket: ranks it failed on
  std::vector<bool> done_;
  std::vector<int> attempts_;
  int done_count_ = 0;
};

}  // namespace dispatcher
