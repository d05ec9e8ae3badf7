// Virtual ranks for the master: a discrete-event link with a virtual clock. The real master
// and Schedule run over it unchanged; only the ranks and the passing of time are simulated.
// Each rank renders its queued buckets one after another, a bucket taking cost / speed
// seconds, and every message takes `latency` plus its size over `bandwidth` to arrive. Unit
// tests give it a render function (real tiles, failures); `dispatcher simulate` gives it
// recorded costs.
#pragma once

#include "dispatcher/core/clock.h"
#include "dispatcher/run/link.h"

#include <functional>
#include <map>
#include <queue>
#include <vector>

namespace dispatcher {

class VirtualClock final : public Clock {
public:
  double now() const override { return now_; }
  void advance_to(double t) { now_ = t > now_ ? t : now_; }

private:
  double now_ = 0;
};

struct SimulatedRank {
  int rank = 1;
  double speed = 1;       // relative: a bucket takes cost / speed
  double startup = 0;     // seconds before its hello (engine preparation)
  double per_bucket = 0;  // fixed seconds per bucket (engine overhead)
  bool hello_ok = true;
  std::string hello_error;
  double dies_at = -1;  // >= 0: the rank stops answering at this time
  bool cancels = true;  // a revoke of the bucket it renders, or a stop, ends that render at once
                        // (the built-in engine and POV-Ray; Blender renders to the end)
  std::string host = "sim";
};

struct SimulatedNetwork {
  double latency = 0;             // seconds per message
  double bandwidth = 0;           // bytes per second (0: infinite)
  double master_per_message = 0;  // master's own seconds per message it receives
};

class SimulatedLink final : public Link {
public:
  // `cost(bucket)`: seconds at speed 1. `render(bucket, rank)` (optional): the tile (pixels) a
  // rank returns, or throws Error (FatalError) for a failed bucket.
  using Cost = std::function<double(const Bucket&)>;
  using Render = std::function<Tile(const Bucket&, int rank)>;
  SimulatedLink(std::vector<SimulatedRank> ranks, SimulatedNetwork network, Cost cost,
                VirtualClock& clock, Render render = {});

  std::vector<int> workers() const override;
  void send(int rank, const Order& order) override;
  std::optional<Message> poll() override;
  bool idle() const override { return events_.empty(); }

  long long messages() const { return messages_; }
  double busy_seconds(int rank) const;

private:
  struct Event {
    double time;
    long long seq;  // ties in send order: the simulation is deterministic
    int rank;
    enum class What { Deliver, Finish, Arrive } what;
    Order order;      // Deliver
    Bucket bucket;    // Finish
    Message message;  // Arrive
    bool operator>(const Event& o) const { return time != o.time ? time > o.time : seq > o.seq; }
  };
  struct State {
    SimulatedRank spec;
    std::vector<Bucket> queue;
    bool rendering = false, stopped = false, said_bye = false;
    double busy = 0;
    Bucket current;             // what it renders
    double finish_at = 0;       // when that ends
    long long finish_seq = -1;  // its Finish event (a cancelled render's is ignored)
  };
  void push(Event e);
  void start_next(State& s);
  double transfer(std::size_t bytes) const;
  void arrive(int rank, Message m, double at);
  void bye(State& s);     // once stopped and done with the bucket it renders, as a worker does
  void cancel(State& s);  // the render in progress ends now, with nothing sent

  std::map<int, State> ranks_;
  SimulatedNetwork network_;
  Cost cost_;
  Render render_;
  VirtualClock& clock_;
  std::priority_queue<Event, std::vector<Event>, std::greater<>> events_;
  long long seq_ = 0, messages_ = 0;
};

}  // namespace dispatcher
