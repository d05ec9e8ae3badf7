#include "dispatcher/run/schedule.h"

#include <algorithm>

namespace dispatcher {

namespace {
const std::deque<int> kNothing;
bool contains(const std::vector<int>& v, int x) { return std::find(v.begin(), v.end(), x) != v.end(); }
void erase_one(std::vector<int>& v, int x) {
  auto it = std::find(v.begin(), v.end(), x);
  if (it != v.end()) v.erase(it);
}
}  // namespace

Schedule::Schedule(int bucket_count, const std::vector<int>& ranks, int prefetch, int max_attempts)
    : prefetch_(std::max(1, prefetch)), max_attempts_(max_attempts),
      by_count_(size_t(prefetch_) + 2), holders_(size_t(bucket_count)),
      failed_on_(size_t(bucket_count)), done_(size_t(bucket_count), false),
      attempts_(size_t(bucket_count), 0) {
  for (int b = 0; b < bucket_count; ++b) pending_.push_back(b);
  int top = ranks.empty() ? -1 : *std::max_element(ranks.begin(), ranks.end());
  held_.resize(size_t(top + 1));
  active_.resize(size_t(top + 1), 0);
  for (int r : ranks) {
    if (active_[r]) continue;
    active_[r] = 1;
    ++active_count_;
    by_count_[0].insert(r);
  }
}

const std::deque<int>& Schedule::held(int rank) const {
  return rank >= 0 && rank < int(held_.size()) ? held_[rank] : kNothing;
}

void Schedule::counted(int rank, int before) {
  by_count_[size_t(before)].erase(rank);
  if (active_[rank]) by_count_[held_[rank].size()].insert(rank);
}

void Schedule::hold(int rank, int bucket) {
  const int before = int(held_[rank].size());
  held_[rank].push_back(bucket);
  holders_[bucket].push_back(rank);
  counted(rank, before);
}

void Schedule::release(int rank, int bucket) {
  auto& mine = held_[rank];
  auto pos = std::find(mine.begin(), mine.end(), bucket);
  if (pos == mine.end()) return;
  const int before = int(mine.size());
  mine.erase(pos);
  erase_one(holders_[bucket], rank);
  counted(rank, before);
}

std::deque<int>::iterator Schedule::next_for(int rank) {
  for (auto it = pending_.begin(); it != pending_.end(); ++it) {
    const auto& f = failed_on_[*it];
    if (f.empty() || !contains(f, rank) || int(f.size()) >= active_count_) return it;
  }
  return pending_.end();
}

std::vector<Schedule::Order> Schedule::fill(int rank) {
  std::vector<Order> orders;
  if (!active(rank)) return orders;
  while (int(held_[rank].size()) < prefetch_) {
    auto next = next_for(rank);
    if (next == pending_.end()) break;
    const int b = *next;
    pending_.erase(next);
    ++attempts_[b];
    hold(rank, b);
    orders.push_back({b, rank});
  }
  if (!held_[rank].empty() || !pending_.empty()) return orders;
  // Tail: take the last queued (not yet started) bucket of the rank holding the most (the
  // lowest such rank), when it holds more than the one it renders.
  int victim = -1;
  for (size_t k = by_count_.size() - 1; k >= 2 && victim < 0; --k)
    if (!by_count_[k].empty()) victim = *by_count_[k].begin();
  if (victim < 0) return orders;
  const int b = held_[victim].back();
  release(victim, b);
  hold(rank, b);
  orders.push_back({b, rank, victim});
  return orders;
}

std::vector<Schedule::Order> Schedule::fill_hungry() {
  std::vector<Order> orders;
  for (size_t k = 0; k < size_t(prefetch_) && !pending_.empty(); ++k) {
    const std::vector<int> ranks(by_count_[k].begin(), by_count_[k].end());
    for (int r : ranks) {
      if (pending_.empty()) break;
      auto o = fill(r);
      orders.insert(orders.end(), o.begin(), o.end());
    }
  }
  return orders;
}

Schedule::Completion Schedule::complete(int rank, int bucket) {
  Completion c;
  const std::vector<int> holding = holders_[bucket];
  for (int r : holding) {
    release(r, bucket);
    if (r != rank) c.revoke_ranks.push_back(r);
  }
  if (done_[bucket]) return {false, {}};
  done_[bucket] = true;
  ++done_count_;
  c.accepted = true;
  return c;
}

void Schedule::mark_done(int bucket) {
  if (done_[bucket]) return;
  auto it = std::find(pending_.begin(), pending_.end(), bucket);
  if (it != pending_.end()) pending_.erase(it);
  done_[bucket] = true;
  ++done_count_;
}

bool Schedule::fail(int rank, int bucket) {
  if (rank >= 0 && rank < int(held_.size())) release(rank, bucket);
  if (done_[bucket]) return true;
  if (!holders_[bucket].empty()) return true;  // another rank has it
  if (attempts_[bucket] >= max_attempts_) return false;
  if (!contains(failed_on_[bucket], rank)) failed_on_[bucket].push_back(rank);
  pending_.push_front(bucket);
  return true;
}

std::vector<int> Schedule::remove_rank(int rank) {
  if (!active(rank)) return {};
  std::vector<int> back(held_[rank].begin(), held_[rank].end());
  for (int b : back) release(rank, b);
  by_count_[0].erase(rank);
  active_[rank] = 0;
  --active_count_;
  std::sort(back.rbegin(), back.rend());
  for (int b : back)
    if (!done_[b] && holders_[b].empty()) pending_.push_front(b);
  std::sort(back.begin(), back.end());
  return back;
}

}  // namespace dispatcher
