#include "dispatcher/run/schedule.h"

#include <algorithm>
#include <limits>

namespace dispatcher {

namespace {
const std::deque<int> kNothing;
bool contains(const std::vector<int>& v, int x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}
void erase_one(std::vector<int>& v, int x) {
  auto it = std::find(v.begin(), v.end(), x);
  if (it != v.end()) v.erase(it);
}
}  // namespace

std::string to_string(SchedulePolicy p) {
  switch (p) {
    case SchedulePolicy::Sequential:
      return "sequential";
    case SchedulePolicy::Cost:
      return "cost";
    case SchedulePolicy::Split:
      return "split";
    case SchedulePolicy::Duplicate:
      return "duplicate";
  }
  return "?";
}

bool parse_policy(const std::string& text, SchedulePolicy& policy) {
  for (auto p : {SchedulePolicy::Sequential, SchedulePolicy::Cost, SchedulePolicy::Split,
                 SchedulePolicy::Duplicate})
    if (text == to_string(p)) {
      policy = p;
      return true;
    }
  return false;
}

Schedule::Schedule(int bucket_count, const std::vector<int>& ranks, int prefetch, int max_attempts,
                   ScheduleOptions options)
    : policy_(options.policy),
      split_(std::move(options.split)),
      prefetch_(std::max(1, prefetch)),
      max_attempts_(max_attempts),
      whole_count_(bucket_count),
      by_count_(size_t(prefetch_) + 3) {
  take_queued_ = options.take_queued;
  for (int b = 0; b < bucket_count; ++b) {
    const double c = b < int(options.cost.size()) ? options.cost[b] : 0;
    add_bucket(-1, b < int(options.group.size()) ? options.group[b] : 0, c);
    pending_.push_back(b);
  }
  int top = ranks.empty() ? -1 : *std::max_element(ranks.begin(), ranks.end());
  held_.resize(size_t(top + 1));
  active_.resize(size_t(top + 1), 0);
  head_.assign(size_t(top + 1), -1);
  head_since_.assign(size_t(top + 1), 0);
  head_key_.assign(size_t(top + 1), 0);
  head_cost_.assign(size_t(top + 1), 0);
  head_rate_.assign(size_t(top + 1), 0);
  rank_cost_.assign(size_t(top + 1), 0);
  rank_time_.assign(size_t(top + 1), 0);
  held_cost_.assign(size_t(top + 1), 0);
  parked_.assign(size_t(top + 1), 0);
  probed_.assign(size_t(top + 1), 0);
  parked_key_.assign(size_t(top + 1), 0);
  for (int r : ranks) {
    if (active_[r]) continue;
    active_[r] = 1;
    ++active_count_;
    by_count_[0].insert(r);
  }
  unmeasured_ = active_count_;
  for (int b = 0; b < bucket_count; ++b) open_cost_ += cost(b);
}

void Schedule::add_bucket(int parent, int group, double c) {
  holders_.emplace_back();
  failed_on_.emplace_back();
  done_.push_back(false);
  attempts_.push_back(0);
  cost_.push_back(c);
  group_.push_back(group);
  parent_.push_back(parent);
  parts_left_.push_back(0);
}

const std::deque<int>& Schedule::held(int rank) const {
  return rank >= 0 && rank < int(held_.size()) ? held_[rank] : kNothing;
}

double Schedule::rate(int rank) const {
  if (rank_time_[rank] > 0) return rank_cost_[rank] / rank_time_[rank];
  return all_time_ > 0 ? all_cost_ / all_time_ : 0;
}

void Schedule::forget_rate(int rank) {
  if (rank_time_[rank] > 0) {
    measured_sum_ -= rate(rank);
    rates_.erase(rates_.find(rate(rank)));
  } else {
    --unmeasured_;
  }
}

void Schedule::measured(int rank, double c, double took) {
  forget_rate(rank);
  rank_time_[rank] += took, rank_cost_[rank] += c;
  all_time_ += took, all_cost_ += c;
  measured_sum_ += rate(rank);
  rates_.insert(rate(rank));
}

bool Schedule::fits(int rank, int bucket) const {
  if (policy_ == SchedulePolicy::Sequential || !(all_time_ > 0)) return true;
  const double mean = all_cost_ / all_time_, mine = rate(rank);
  const double sum = measured_sum_ + unmeasured_ * mean;
  const double fastest =
      std::max(unmeasured_ > 0 ? mean : 0, rates_.empty() ? 0 : *rates_.rbegin());
  if (!(mine > 0) || !(sum > 0) || mine >= fastest) return true;
  // The last busy rank takes what is left: someone must.
  const int idle = int(by_count_[0].size() + parked_by_speed_.size());
  if (held_[rank].empty() && active_count_ - idle <= 0) return true;
  // The work left: what is not done, less what the ranks have rendered of the buckets they are
  // on (each at the rate it had when it started).
  const double progress =
      std::clamp(now_ * heads_rate_ - heads_rate_since_, 0.0, std::max(0.0, heads_cost_));
  const double left = std::max(0.0, open_cost_ - progress);
  const double finish = (held_cost_[rank] + cost(bucket)) / mine;
  return finish <= left / sum + cost(bucket) / fastest;
}

void Schedule::park(int rank) {
  by_count_[0].erase(rank);
  parked_[rank] = 1;
  parked_key_[rank] = -rate(rank);
  parked_by_speed_.insert({parked_key_[rank], rank});
}

void Schedule::unpark(int rank) {
  parked_by_speed_.erase({parked_key_[rank], rank});
  parked_[rank] = 0;
  if (active_[rank]) by_count_[held_[rank].size()].insert(rank);
}

void Schedule::track_head(int rank) {
  const int front = held_[rank].empty() ? -1 : held_[rank].front();
  if (front == head_[rank]) return;
  if (policy_ == SchedulePolicy::Duplicate && head_[rank] >= 0)
    heads_.erase({head_key_[rank], rank});
  if (head_[rank] >= 0) {
    heads_cost_ -= head_cost_[rank];
    heads_rate_ -= head_rate_[rank];
    heads_rate_since_ -= head_rate_[rank] * head_since_[rank];
  }
  head_[rank] = front;
  head_since_[rank] = now_;
  if (front >= 0) {
    head_cost_[rank] = cost(front);
    head_rate_[rank] = rate(rank);
    heads_cost_ += head_cost_[rank];
    heads_rate_ += head_rate_[rank];
    heads_rate_since_ += head_rate_[rank] * now_;
  }
  if (front < 0 || policy_ != SchedulePolicy::Duplicate) return;
  const double r = rate(rank);
  head_key_[rank] = r > 0 ? now_ + cost(front) / r : std::numeric_limits<double>::infinity();
  heads_.insert({head_key_[rank], rank});
}

void Schedule::counted(int rank, int before) {
  by_count_[size_t(before)].erase(rank);
  if (active_[rank]) by_count_[held_[rank].size()].insert(rank);
  track_head(rank);
}

void Schedule::hold(int rank, int bucket) {
  const int before = int(held_[rank].size());
  held_[rank].push_back(bucket);
  held_cost_[rank] += cost(bucket);
  holders_[bucket].push_back(rank);
  counted(rank, before);
}

void Schedule::release(int rank, int bucket) {
  auto& mine = held_[rank];
  auto pos = std::find(mine.begin(), mine.end(), bucket);
  if (pos == mine.end()) return;
  const int before = int(mine.size());
  mine.erase(pos);
  held_cost_[rank] = mine.empty() ? 0 : std::max(0.0, held_cost_[rank] - cost(bucket));
  erase_one(holders_[bucket], rank);
  counted(rank, before);
}

std::deque<int>* Schedule::next_for(int rank, std::deque<int>::iterator& found) {
  for (auto* q : {&retry_, &pending_})
    for (auto it = q->begin(); it != q->end(); ++it) {
      const auto& f = failed_on_[*it];
      if (f.empty() || !contains(f, rank) || int(f.size()) >= active_count_) {
        found = it;
        return q;
      }
    }
  return nullptr;
}

void Schedule::predict(int bucket, double c) {
  if (bucket < 0 || bucket >= int(cost_.size())) return;
  cost_[bucket] = c;
  ordered_groups_.erase(group_[bucket]);
}

// Most expensive first among the pending buckets of the frame at the front of the queue (they
// are contiguous: the queue is in frame order, and a frame is ordered before it starts).
void Schedule::order_front_group() {
  if (policy_ == SchedulePolicy::Sequential || pending_.empty()) return;
  const int g = group_[pending_.front()];
  if (!ordered_groups_.insert(g).second) return;
  auto end = std::find_if(pending_.begin(), pending_.end(), [&](int b) { return group_[b] != g; });
  std::stable_sort(pending_.begin(), end, [&](int a, int b) { return cost_[a] > cost_[b]; });
}

// Once, when fewer buckets are pending than the ranks can hold: each pending bucket is replaced
// by its parts, in its place, most expensive first.
void Schedule::split_tail() {
  if (policy_ != SchedulePolicy::Split || split_done_ || !split_) return;
  if (int(pending_.size()) >= active_count_ * prefetch_) return;
  split_done_ = true;
  std::deque<int> cut;
  for (int b : pending_) {
    const std::vector<double> parts =
        parent_[b] < 0 ? split_(b, int(done_.size())) : std::vector<double>{};
    if (parts.empty()) {
      cut.push_back(b);
      continue;
    }
    const int first = int(done_.size());
    open_cost_ -= cost(b);
    for (double c : parts) add_bucket(b, group_[b], c);
    for (int i = first; i < int(done_.size()); ++i) open_cost_ += cost(i);
    parts_left_[b] = int(parts.size());
    std::vector<int> ids;
    for (int i = 0; i < int(parts.size()); ++i) ids.push_back(first + i);
    std::stable_sort(ids.begin(), ids.end(), [&](int x, int y) { return cost_[x] > cost_[y]; });
    cut.insert(cut.end(), ids.begin(), ids.end());
  }
  pending_ = std::move(cut);
}

// When `holder` is expected to finish the bucket it renders: its predicted end, or, once
// overdue, as far again as it has taken (assumed half done).
double Schedule::expected_end(int holder) const {
  const double key = head_key_[holder];
  return key >= now_ ? key : now_ + (now_ - head_since_[holder]);
}

// The in-flight bucket expected to finish last (by its best copy), when `rank` (idle) would
// finish it sooner than every rank rendering it; -1 otherwise. A bucket runs on at most
// kMaxCopies ranks (a full one gives way to the next): a slow rank that took a copy first does
// not keep a faster one that comes free later from taking another.
int Schedule::duplicate_for(int rank) {
  if (policy_ != SchedulePolicy::Duplicate) return -1;
  const double mine = rate(rank);
  if (!(mine > 0)) return -1;
  for (auto it = heads_.rbegin(); it != heads_.rend(); ++it) {
    const int holder = it->second, b = head_[holder];
    if (b < 0 || done_[b]) continue;
    if (int(holders_[b].size()) >= kMaxCopies || contains(holders_[b], rank)) continue;
    double best = std::numeric_limits<double>::infinity();
    for (int h : holders_[b])
      if (head_[h] == b) best = std::min(best, expected_end(h));
    if (expected_end(holder) > best) continue;  // not this bucket's best copy: that one decides
    return now_ + cost(b) / mine < best ? b : -1;
  }
  return -1;
}

std::vector<Schedule::Order> Schedule::fill(int rank) {
  std::vector<Order> orders;
  if (!active(rank)) return orders;
  if (parked_[rank]) unpark(rank);
  split_tail();
  // The cost-ordered policies: one bucket, the cheapest, until the rank's speed is measured.
  const int room = policy_ != SchedulePolicy::Sequential && !(rank_time_[rank] > 0) ? 1 : prefetch_;
  while (int(held_[rank].size()) < room) {
    order_front_group();
    std::deque<int>::iterator next;
    auto* queue = next_for(rank, next);
    if (!queue) break;
    const int cheapest = queue == &pending_ ? pending_.back() : -1;
    if (cheapest >= 0 && policy_ != SchedulePolicy::Sequential && !(rank_time_[rank] > 0) &&
        !probed_[rank] && active_count_ > 1 && group_[cheapest] == group_[*next] &&
        cost(cheapest) < cost(*next) && !contains(failed_on_[cheapest], rank)) {
      // A rank whose speed is not known yet measures it on the frame's cheapest bucket, so
      // that a slow rank does not start on the most expensive one.
      next = std::prev(pending_.end());
      probed_[rank] = 1;
    } else if (queue == &pending_ && !fits(rank, *next)) {
      // Too big for this rank now: the frame's cheapest pending bucket, or nothing yet.
      const int last = pending_.back();
      if (group_[last] != group_[*next] || contains(failed_on_[last], rank) || !fits(rank, last)) {
        if (held_[rank].empty()) park(rank);
        return orders;
      }
      next = std::prev(pending_.end());
    }
    const int b = *next;
    queue->erase(next);
    ++attempts_[b];
    hold(rank, b);
    orders.push_back({b, rank});
    split_tail();
  }
  if (!held_[rank].empty() || waiting()) return orders;
  // Tail: take the last queued (not yet started) bucket of the rank holding the most (the
  // lowest such rank), when it holds more than the one it renders.
  int victim = -1;
  for (size_t k = by_count_.size() - 1; take_queued_ && k >= 2 && victim < 0; --k)
    if (!by_count_[k].empty()) victim = *by_count_[k].begin();
  if (victim >= 0 && fits(rank, held_[victim].back())) {
    const int b = held_[victim].back();
    release(victim, b);
    hold(rank, b);
    orders.push_back({b, rank, victim});
    return orders;
  }
  if (const int b = duplicate_for(rank); b >= 0) {
    ++attempts_[b];
    hold(rank, b);
    orders.push_back({b, rank});
  }
  return orders;
}

std::vector<Schedule::Order> Schedule::fill_hungry() {
  std::vector<Order> orders;
  for (size_t k = 0; returned_ && k < size_t(prefetch_) && waiting(); ++k) {
    const std::vector<int> ranks(by_count_[k].begin(), by_count_[k].end());
    for (int r : ranks) {
      if (!waiting()) break;
      auto o = fill(r);
      orders.insert(orders.end(), o.begin(), o.end());
    }
  }
  returned_ = false;
  // Parked ranks, fastest first, until one still finds nothing that fits.
  while (waiting() && !parked_by_speed_.empty()) {
    auto o = fill(parked_by_speed_.begin()->second);
    if (o.empty()) break;
    orders.insert(orders.end(), o.begin(), o.end());
  }
  return orders;
}

Schedule::Completion Schedule::complete(int rank, int bucket) {
  Completion c;
  if (rank >= 0 && rank < int(head_.size()) && head_[rank] == bucket && !done_[bucket]) {
    const double took = now_ - head_since_[rank];
    if (took > 0 && active_[rank]) measured(rank, cost(bucket), took);
  }
  const std::vector<int> holding = holders_[bucket];
  for (int r : holding) {
    release(r, bucket);
    if (r != rank) c.revoke_ranks.push_back(r);
  }
  if (done_[bucket]) return {false, {}, -1};
  done_[bucket] = true;
  open_cost_ -= cost(bucket);
  c.accepted = true;
  const int p = parent_[bucket];
  if (p < 0) {
    ++done_count_;
    c.whole = bucket;
  } else if (--parts_left_[p] == 0) {
    done_[p] = true;
    ++done_count_;
    c.whole = p;
  }
  return c;
}

void Schedule::mark_done(int bucket) {
  if (done_[bucket]) return;
  for (auto* q : {&retry_, &pending_}) {
    auto it = std::find(q->begin(), q->end(), bucket);
    if (it != q->end()) q->erase(it);
  }
  done_[bucket] = true;
  open_cost_ -= cost(bucket);
  ++done_count_;
}

bool Schedule::fail(int rank, int bucket) {
  if (rank >= 0 && rank < int(held_.size())) release(rank, bucket);
  if (done_[bucket]) return true;
  if (!holders_[bucket].empty()) return true;  // another rank has it
  if (attempts_[bucket] >= max_attempts_) return false;
  if (!contains(failed_on_[bucket], rank)) failed_on_[bucket].push_back(rank);
  retry_.push_front(bucket);
  returned_ = true;
  return true;
}

std::vector<int> Schedule::remove_rank(int rank) {
  if (!active(rank)) return {};
  std::vector<int> back(held_[rank].begin(), held_[rank].end());
  for (int b : back) release(rank, b);
  if (parked_[rank]) unpark(rank);
  by_count_[0].erase(rank);
  forget_rate(rank);
  active_[rank] = 0;
  --active_count_;
  returned_ = true;
  std::sort(back.rbegin(), back.rend());
  for (int b : back)
    if (!done_[b] && holders_[b].empty()) retry_.push_front(b);
  std::sort(back.begin(), back.end());
  return back;
}

}  // namespace dispatcher
