// Which bucket goes to which rank next. Pure logic, no MPI, no clock of its own (the master
// tells it the time): the same code runs under mpirun, in single-process renders, in unit
// tests and in the simulator of large clusters.
//
// Pull-based, as in the paper: a rank that finishes a bucket gets the next one. Each rank holds
// up to `prefetch` buckets (the one it renders and the ones queued behind it), so it never waits
// for a round trip. At the tail, when nothing is pending, an idle rank takes over a bucket that
// another rank holds but has not started (the master revokes it there).
//
// Policies (the order and the tail; the pixels never depend on them):
//   sequential  the partition's order (the paper's)
//   cost        most expensive first within each frame, by predicted cost (an earlier run's
//               report, or the same tile of the frame before)
//   split       cost order; when fewer buckets are pending than the ranks can hold, each one
//               pending is cut into parts (once), so that no rank waits for one large bucket
//   duplicate   cost order; an idle rank at the tail renders again the bucket expected to
//               finish last, when it would finish it sooner; the first result wins and the
//               other rank's copy is dropped when it arrives
//
// The cost-ordered policies also fit buckets to the ranks' measured speeds: a rank measures its
// speed on one of the frame's cheapest buckets first, and takes a bucket only when it would finish
// it no later than the fastest rank could (after that rank's share of the work left); otherwise it
// takes the frame's cheapest pending bucket, or waits (parked) until one fits. The last busy rank
// always takes one, so the job never stalls.
//
// Every event costs O(prefetch + log ranks): no call walks all ranks or all queues, so the
// master stays fast at 10^4 simulated ranks (the split pass walks the pending buckets once).
#pragma once

#include <deque>
#include <functional>
#include <set>
#include <string>
#include <vector>

namespace dispatcher {

enum class SchedulePolicy { Sequential, Cost, Split, Duplicate };
std::string to_string(SchedulePolicy policy);
// "sequential", "cost", "split", "duplicate"; false for anything else.
bool parse_policy(const std::string& text, SchedulePolicy& policy);

struct ScheduleOptions {
  SchedulePolicy policy = SchedulePolicy::Sequential;
  std::vector<double> cost;  // predicted cost per bucket (empty or 0: unknown, all alike)
  std::vector<int> group;    // per bucket: its frame's position; the cost order stays within it
  // Split: the predicted costs of the parts bucket `b` is cut into (their ids are first_part,
  // first_part + 1, ...), or nothing when it cannot be cut.
  std::function<std::vector<double>(int b, int first_part)> split;
  // At the tail, an idle rank takes a bucket another rank holds but has not started; false when
  // the engine starts the buckets a rank holds at once (taking one would waste its work).
  bool take_queued = true;
};

class Schedule {
public:
  Schedule(int bucket_count, const std::vector<int>& ranks, int prefetch, int max_attempts = 3,
           ScheduleOptions options = {});

  struct Order {
    int bucket;
    int rank;
    int revoke_from = -1;  // >= 0: this rank held the bucket and must drop it
  };
  // The time now (seconds, any origin): the duplicate policy's estimates use it.
  void set_time(double now) { now_ = now; }
  // Buckets to send to `rank` now.
  std::vector<Order> fill(int rank);
  // Buckets to send to every rank with room for more, while buckets are pending (after a
  // failure or a lost rank put some back).
  std::vector<Order> fill_hungry();

  struct Completion {
    bool accepted = false;          // false: a duplicate of a bucket already done
    std::vector<int> revoke_ranks;  // other ranks still holding the bucket: tell them to drop it
    int whole = -1;                 // the partition's bucket this completed (a part's parent)
  };
  Completion complete(int rank, int bucket);

  // The bucket failed on `rank`. True: it goes back to the front of the queue (to be given to
  // another rank where there is one); false: it has used all its attempts.
  bool fail(int rank, int bucket);

  // A rank is gone (lost, or blocklisted): what it held goes back to the front of the queue, in
  // bucket order, and it gets nothing more. Returns what it held.
  std::vector<int> remove_rank(int rank);

  // A better prediction of a bucket's cost (the same tile, measured in the frame before). A
  // frame whose buckets have not started is ordered again when its turn comes.
  void predict(int bucket, double cost);

  bool finished() const { return done_count_ == whole_count_; }
  int done_count() const { return done_count_; }
  int bucket_count() const { return int(done_.size()); }  // parts included
  int attempts(int bucket) const { return attempts_[bucket]; }
  bool done(int bucket) const { return done_[bucket]; }
  int parent(int bucket) const { return parent_[bucket]; }  // -1: a bucket of the partition
  const std::deque<int>& held(int rank) const;
  const std::vector<int>& holders(int bucket) const { return holders_[bucket]; }
  bool active(int rank) const { return rank >= 0 && rank < int(active_.size()) && active_[rank]; }
  int active_count() const { return active_count_; }
  // Marks `bucket` done without a rank (its result came from elsewhere: a journal).
  void mark_done(int bucket);

private:
  // The first waiting bucket for `rank` (retries first): one that has not failed there, where
  // possible.
  std::deque<int>* next_for(int rank, std::deque<int>::iterator& it);
  bool waiting() const { return !retry_.empty() || !pending_.empty(); }
  void hold(int rank, int bucket);
  void release(int rank, int bucket);
  void counted(int rank, int before);  // re-files `rank` after its held count changed
  void order_front_group();            // cost order for the frame about to start
  void split_tail();
  int duplicate_for(int rank);  // the bucket `rank` should render again, or -1
  double expected_end(int holder) const;
  static constexpr int kMaxCopies = 3;  // ranks rendering one bucket at once (duplicate policy)
  double cost(int bucket) const { return cost_[bucket] > 0 ? cost_[bucket] : 1.0; }
  double rate(int rank) const;  // cost per second, as measured so far
  void forget_rate(int rank);   // takes the rank's rate out of the sums (before it changes)
  void measured(int rank, double cost, double seconds);
  // Whether `rank` should take `bucket` now (the fit above); always for `sequential`.
  bool fits(int rank, int bucket) const;
  void park(int rank);
  void unpark(int rank);
  void track_head(int rank);  // the bucket at the front of the rank's queue: started now
  void add_bucket(int parent, int group, double cost);

  SchedulePolicy policy_;
  std::function<std::vector<double>(int, int)> split_;
  int prefetch_, max_attempts_, whole_count_;
  std::deque<int> retry_, pending_;
  std::vector<std::deque<int>> held_;  // by rank id
  std::vector<char> active_;           // by rank id
  int active_count_ = 0;
  std::vector<std::set<int>> by_count_;      // ranks holding exactly k buckets
  std::vector<std::vector<int>> holders_;    // by bucket: ranks holding it
  std::vector<std::vector<int>> failed_on_;  // by bucket: ranks it failed on
  std::vector<bool> done_;
  std::vector<int> attempts_;
  std::vector<double> cost_;
  std::vector<int> group_, parent_, parts_left_;
  std::set<int> ordered_groups_;  // groups in cost order since their last prediction
  bool split_done_ = false;
  bool take_queued_ = true;
  bool returned_ = false;  // a failure or a lost rank put buckets back: fill_hungry looks wider
  int done_count_ = 0;
  // Time: when each rank's front bucket started, and what each rank did per second.
  double now_ = 0, all_cost_ = 0, all_time_ = 0;
  std::vector<int> head_;  // by rank: the bucket at the front, or -1
  std::vector<double> head_since_, head_key_, rank_cost_, rank_time_;
  std::set<std::pair<double, int>> heads_;  // (expected finish, rank): duplicate policy
  // The fit: the cost not done yet, what each rank holds, the measured rates (their sum over
  // the active ranks that have one, how many have none, the largest), the parked ranks.
  double open_cost_ = 0, measured_sum_ = 0;
  int unmeasured_ = 0;
  std::vector<double> held_cost_;
  std::vector<char> parked_, probed_;
  std::multiset<double> rates_;
  std::set<std::pair<double, int>> parked_by_speed_;  // (-rate when parked, rank)
  std::vector<double> parked_key_;
  // The buckets being rendered: their costs, the rates of their ranks, rate x start time.
  double heads_cost_ = 0, heads_rate_ = 0, heads_rate_since_ = 0;
  std::vector<double> head_cost_, head_rate_;
};

}  // namespace dispatcher
