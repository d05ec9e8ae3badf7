#include "dispatcher/run/worker.h"

#include "adapters/process/memory.h"
#include "dispatcher/core/clock.h"
#include "dispatcher/core/memory.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <future>
#include <thread>

namespace dispatcher {

std::string host_name() {
  char buf[256] = {};
  gethostname(buf, sizeof buf - 1);
  return buf;
}

double load_average() {
  double one = 0;
  return getloadavg(&one, 1) == 1 ? one : 0;
}

double cpu_seconds_with_children() {
  rusage self{}, children{};
  getrusage(RUSAGE_SELF, &self);
  getrusage(RUSAGE_CHILDREN, &children);
  auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
  return seconds(self.ru_utime) + seconds(self.ru_stime) + seconds(children.ru_utime) +
         seconds(children.ru_stime);
}

WorkerHello prepare_engine(Engine& engine, const EngineJob& job, const Resources& resources) {
  WorkerHello h;
  h.host = host_name();
  h.cores = int(std::max(1u, std::thread::hardware_concurrency()));
  try {
    engine.prepare(job, resources);
    h.ok = true;
    h.load_average = load_average();
    h.features = engine.features();
    h.notes = engine.notes();
  } catch (const std::exception& e) {
    h.error = e.what();
  }
  return h;
}

Message render_bucket(Engine& engine, const Bucket& bucket, int rank, double epoch,
                      const Pacing& pacing, const std::atomic<bool>* cancelled) {
  Message m(Message::Kind::Result);
  m.rank = rank;
  m.bucket = bucket.id;
  m.start = now_seconds() - epoch;
  const double cpu_before = cpu_seconds_with_children();
  try {
    m.tile = engine.render(bucket);
    m.tile.bucket = bucket;
    if (m.tile.cpu_seconds <= 0) m.tile.cpu_seconds = cpu_seconds_with_children() - cpu_before;
  } catch (const std::exception& e) {
    m.kind = Message::Kind::Failed;
    m.error = e.what();
    m.fatal = dynamic_cast<const FatalError*>(&e) != nullptr;
  }
  m.end = now_seconds() - epoch;
  if (pacing.factor > 0 && m.kind == Message::Kind::Result) {
    const double target = pacing.factor * m.tile.cpu_seconds / pacing.speed;
    const double until = m.start + target;  // waited out in steps, so a cancel ends it
    for (double t = m.end; t < until && !(cancelled && *cancelled); t = now_seconds() - epoch)
      std::this_thread::sleep_for(std::chrono::duration<double>(std::min(0.01, until - t)));
    m.end = now_seconds() - epoch;
    m.tile.seconds = m.end - m.start;
  }
  if (cancelled && *cancelled)
    m.kind = Message::Kind::Failed, m.error = "cancelled", m.fatal = false;
  return m;
}

bool run_worker(Engine& engine, const EngineJob& job, const Resources& resources, WorkerPort& port,
                int rank, double epoch, const Pacing& pacing) {
  Message hello(Message::Kind::Hello);
  hello.rank = rank;
  hello.hello = prepare_engine(engine, job, resources);
  port.send(hello);

  std::deque<Bucket> queue;
  bool peers_lost = false, stop = false;
  int cancelled = 0;
  // One order: queue the bucket, drop a revoked one from the queue, or stop. True when it
  // makes the bucket in progress (`current`; -1: none) unwanted: its revoke, or the stop.
  auto take = [&](const Order& o, int current) {
    if (o.kind == Order::Kind::Bucket) queue.push_back(o.bucket);
    if (o.kind == Order::Kind::Revoke)
      std::erase_if(queue, [&](const Bucket& b) { return b.id == o.bucket_id; });
    if (o.kind == Order::Kind::Stop) stop = true, peers_lost = o.peers_lost;
    return o.kind == Order::Kind::Stop || (o.kind == Order::Kind::Revoke && o.bucket_id == current);
  };
  while (!stop) {
    // Take every order waiting; wait for one when there is nothing to render.
    while (auto order = port.receive(queue.empty())) {
      take(*order, -1);
      if (stop) break;
    }
    if (stop || queue.empty()) continue;
    const Bucket bucket = queue.front();
    queue.pop_front();
    if (!queue.empty()) engine.upcoming({queue.begin(), queue.end()});
    // The bucket renders on a thread of its own while this one keeps taking orders: a revoke
    // of this very bucket (another rank's copy came first) or a stop cancels it, and nothing
    // is sent for it.
    std::atomic<bool> unwanted{false};
    auto result = std::async(std::launch::async, [&] {
      return render_bucket(engine, bucket, rank, epoch, pacing, &unwanted);
    });
    // Every 10 ms, or every millisecond while it is unwanted or a result is still leaving.
    while (result.wait_for(std::chrono::milliseconds(unwanted || port.progress() ? 1 : 10)) !=
           std::future_status::ready) {
      bool more = false;
      while (auto order = port.receive(false)) {
        if (take(*order, bucket.id)) unwanted = true;
        more = more || order->kind == Order::Kind::Bucket;
      }
      // A bucket that arrived while this one renders may begin now, not when this one ends.
      if (more && !unwanted) engine.upcoming({queue.begin(), queue.end()});
      if (unwanted) engine.cancel();  // again until it ends: it may not have started yet
    }
    Message m = result.get();
    if (!unwanted)
      port.send(m);
    else if (m.kind == Message::Kind::Failed)  // it stopped (an engine that cannot is dropped)
      ++cancelled;
  }
  Message bye(Message::Kind::Bye);
  bye.rank = rank;
  bye.bye = {engine.starts(),  process_cpu_seconds(),   load_average(),
             peak_rss_bytes(), engine_peak_rss_bytes(), cancelled};
  port.send(bye);
  return peers_lost;
}

}  // namespace dispatcher
