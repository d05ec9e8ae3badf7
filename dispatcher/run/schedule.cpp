#include "dispatcher/run/schedule.h"

#include <algorithm>

namespace dispatcher {

Schedule::Schedule(int bucket_count, const std::vector<int>& ranks, int prefetch, int max_attempts)
    : ranks_(ranks), prefetch_(std::max(1, prefetch)), max_attempts_(max_attempts),
      done_(bucket_count, false), attempts_(bucket_count, 0) {
  for (int b = 0; b < bucket_count; ++b) pending_.push_back(b);
  for (int r : ranks_) held_[r];
}

std::deque<int>::iterator Schedule::next_for(int rank) {
  for (auto it = pending_.begin(); it != pending_.end(); ++it) {
    auto f = failed_on_.find(*it);
    if (f == failed_on_.end()) return it;
    bool failed_here = std::find(f->second.begin(), f->second.end(), rank) != f->second.end();
    bool failed_everywhere = f->second.size() >= ranks_.size();
    if (!failed_here || failed_everywhere) return it;
  }
  return pending_.end();
}

std::vector<Schedule::Order> Schedule::fill(int rank) {
  std::vector<Order> orders;
  auto it = held_.find(rank);
  if (it == held_.end()) return orders;
  auto& mine = it->second;
  while (int(mine.size()) < prefetch_) {
    auto next = next_for(rank);
    if (next == pending_.end()) break;
    int b = *next;
    pending_.erase(next);
    ++attempts_[b];
    mine.push_back(b);
    orders.push_back({b, rank});
  }
  if (!mine.empty() || !pending_.empty()) return orders;
  // Tail: take the last queued (not yet started) bucket of the rank holding the most.
  int victim = -1;
  size_t most = 1;
  for (auto& [r, held] : held_)
    if (r != rank && held.size() > most) most = held.size(), victim = r;
  if (victim < 0) return orders;
  int b = held_[victim].back();
  held_[victim].pop_back();
  mine.push_back(b);
  orders.push_back({b, rank, victim});
  return orders;
}

Schedule::Completion Schedule::complete(int rank, int bucket) {
  Completion c;
  for (auto& [r, held] : held_) {
    auto pos = std::find(held.begin(), held.end(), bucket);
    if (pos == held.end()) continue;
    held.erase(pos);
    if (r != rank) c.revoke_ranks.push_back(r);
  }
  if (done_[bucket]) return {false, {}};
  done_[bucket] = true;
  ++done_count_;
  c.accepted = true;
  return c;
}

bool Schedule::fail(int rank, int bucket) {
  auto& held = held_[rank];
  auto pos = std::find(held.begin(), held.end(), bucket);
  if (pos != held.end()) held.erase(pos);
  if (done_[bucket]) return true;
  for (auto& [r, h] : held_)
    if (std::find(h.begin(), h.end(), bucket) != h.end()) return true;  // another rank has it
  if (attempts_[bucket] >= max_attempts_) return false;
  auto& f = failed_on_[bucket];
  if (std::find(f.begin(), f.end(), rank) == f.end()) f.push_back(rank);
  pending_.push_front(bucket);
  return true;
}

void Schedule::remove_rank(int rank) {
  auto it = held_.find(rank);
  if (it == held_.end()) return;
  std::vector<int> back(it->second.begin(), it->second.end());
  held_.erase(it);
  ranks_.erase(std::remove(ranks_.begin(), ranks_.end(), rank), ranks_.end());
  std::sort(back.rbegin(), back.rend());
  for (int b : back)
    if (!done_[b]) pending_.push_front(b);
}

}  // namespace dispatcher
