#include "dispatcher/simulate/simulated_link.h"

#include <algorithm>

namespace dispatcher {

SimulatedLink::SimulatedLink(std::vector<SimulatedRank> ranks, SimulatedNetwork network, Cost cost,
                             VirtualClock& clock, Render render)
    : network_(network), cost_(std::move(cost)), render_(std::move(render)), clock_(clock) {
  for (auto& r : ranks) {
    State& s = ranks_[r.rank];
    s.spec = r;
    Message hello(Message::Kind::Hello);
    hello.hello.ok = r.hello_ok;
    hello.hello.error = r.hello_error;
    hello.hello.host = r.host;
    arrive(r.rank, hello, clock_.now() + r.startup);
  }
}

std::vector<int> SimulatedLink::workers() const {
  std::vector<int> w;
  for (auto& [r, s] : ranks_) w.push_back(r);
  return w;
}

double SimulatedLink::busy_seconds(int rank) const {
  auto it = ranks_.find(rank);
  return it == ranks_.end() ? 0 : it->second.busy;
}

double SimulatedLink::transfer(std::size_t bytes) const {
  return network_.latency + (network_.bandwidth > 0 ? double(bytes) / network_.bandwidth : 0);
}

void SimulatedLink::push(Event e) {
  e.seq = seq_++;
  events_.push(std::move(e));
}

void SimulatedLink::arrive(int rank, Message m, double at) {
  m.rank = rank;
  // A result without pixels (recorded costs only) weighs what float RGBA would.
  const std::size_t values = m.kind != Message::Kind::Result || !m.tile.pixels.empty()
                                 ? m.tile.pixels.size()
                                 : std::size_t(m.tile.bucket.rect.area()) * 4;
  const std::size_t bytes = 64 + values * sizeof(float);
  Event e{at + transfer(bytes), 0, rank, Event::What::Arrive, {}, {}, std::move(m)};
  push(std::move(e));
}

void SimulatedLink::send(int rank, const Order& order) {
  push({clock_.now() + transfer(64), 0, rank, Event::What::Deliver, order, {}, Message()});
}

void SimulatedLink::bye(State& s) {
  if (!s.stopped || s.rendering || s.said_bye) return;
  s.said_bye = true;
  Message m(Message::Kind::Bye);
  m.bye = {1, s.busy};
  arrive(s.spec.rank, m, clock_.now());
}

void SimulatedLink::start_next(State& s) {
  if (s.rendering || s.queue.empty() || s.stopped) return;
  const Bucket b = s.queue.front();
  s.queue.erase(s.queue.begin());
  s.rendering = true;
  const double seconds = s.spec.per_bucket + cost_(b) / s.spec.speed;
  s.busy += seconds;
  s.current = b;
  s.finish_at = clock_.now() + seconds;
  push({s.finish_at, 0, s.spec.rank, Event::What::Finish, {}, b, Message()});
  s.finish_seq = seq_ - 1;
}

void SimulatedLink::cancel(State& s) {
  if (!s.rendering || !s.spec.cancels) return;
  s.rendering = false;
  s.busy -= std::max(0.0, s.finish_at - clock_.now());
  s.finish_seq = -1;
}

std::optional<Message> SimulatedLink::poll() {
  while (!events_.empty()) {
    Event e = events_.top();
    events_.pop();
    clock_.advance_to(e.time);
    State& s = ranks_.at(e.rank);
    const bool dead = s.spec.dies_at >= 0 && e.time >= s.spec.dies_at;
    switch (e.what) {
      case Event::What::Deliver:
        if (dead) break;
        if (e.order.kind == Order::Kind::Bucket) s.queue.push_back(e.order.bucket);
        if (e.order.kind == Order::Kind::Revoke) {
          std::erase_if(s.queue, [&](const Bucket& b) { return b.id == e.order.bucket_id; });
          if (s.rendering && s.current.id == e.order.bucket_id) cancel(s);
        }
        if (e.order.kind == Order::Kind::Stop) {
          s.stopped = true;
          cancel(s);
          bye(s);
        }
        start_next(s);
        break;
      case Event::What::Finish: {
        if (e.seq != s.finish_seq) break;  // cancelled
        s.rendering = false;
        if (dead) break;
        Message m(Message::Kind::Result);
        m.bucket = e.bucket.id;
        m.end = clock_.now();
        m.start = m.end - (s.spec.per_bucket + cost_(e.bucket) / s.spec.speed);
        try {
          if (render_) m.tile = render_(e.bucket, e.rank);
          m.tile.bucket = e.bucket;
          m.tile.seconds = m.tile.cpu_seconds = m.end - m.start;
        } catch (const std::exception& ex) {
          m.kind = Message::Kind::Failed;
          m.error = ex.what();
          m.fatal = dynamic_cast<const FatalError*>(&ex) != nullptr;
        }
        arrive(e.rank, std::move(m), clock_.now());
        start_next(s);
        bye(s);
        break;
      }
      case Event::What::Arrive:
        if (s.spec.dies_at >= 0 && e.time - transfer(0) >= s.spec.dies_at) break;
        ++messages_;
        if (network_.master_per_message > 0)  // the master is busy with it for this long
          clock_.advance_to(clock_.now() + network_.master_per_message);
        return std::move(e.message);
    }
  }
  return std::nullopt;  // nothing will ever happen again: the master would wait forever
}

}  // namespace dispatcher
