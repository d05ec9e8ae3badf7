#include "dispatcher/run/master.h"

#include "dispatcher/run/progress.h"
#include "dispatcher/run/schedule.h"

#include <fmt/format.h>

#include <map>
#include <set>

namespace dispatcher {

namespace {

std::string describe(const Bucket& b) {
  return fmt::format("bucket {} (frame {}, pixels {},{}-{},{}, samples {}-{})", b.id, b.frame,
                     b.rect.x0, b.rect.y0, b.rect.x1, b.rect.y1, b.sample_begin, b.sample_end);
}

class Master {
public:
  Master(const Job& job, const Partition& partition, Link& link, const Clock& clock,
         const MasterOptions& options, const FrameTap* tap)
      : job_(job), partition_(partition), link_(link), clock_(clock), options_(options),
        workers_(link.workers()),
        schedule_(int(partition.buckets.size()), workers_, job.prefetch, job.retries + 1),
        frames_(job, partition, tap), progress_(schedule_.bucket_count(), options.progress) {
    report_.job = job;
    report_.partition = partition;
    report_.ranks = options.mpi_ranks;
    report_.buckets.resize(partition.buckets.size());
    for (int r : workers_) ranks_[r].rank = r;
  }

  // Algorithm 1.
  RunReport run() {
    const double start = clock_.now(), cpu_start = process_cpu_seconds();
    collect_hellos();  // every rank prepares its engine first: a bad scene fails before any bucket
    for (int r : workers_) dispatch(schedule_.fill(r));  // give each rank its first buckets
    while (!schedule_.finished()) {
      auto m = link_.poll();  // wait for a finished bucket
      if (!m) continue;
      if (m->kind == Message::Kind::Result)
        on_result(*m);  // add it to the image
      else if (m->kind == Message::Kind::Failed)
        on_failure(*m);
      else
        continue;
      dispatch(schedule_.fill(m->rank));  // give that rank the next bucket
      dispatch(schedule_.fill_hungry());  // and any rank a retry or a lost rank left room for
    }
    progress_.finish();
    stop_all();  // "stop"
    report_.wall_seconds = clock_.now() - (options_.epoch >= 0 ? options_.epoch : start);
    report_.master_cpu_seconds = process_cpu_seconds() - cpu_start;
    for (auto& [r, rec] : ranks_) report_.workers.push_back(rec);
    return std::move(report_);
  }

private:
  void collect_hellos() {
    std::string first_error;
    int errors = 0;
    std::set<std::string> notes;
    for (std::set<int> waiting(workers_.begin(), workers_.end()); !waiting.empty();) {
      auto m = link_.poll();
      if (!m || m->kind != Message::Kind::Hello || !waiting.erase(m->rank)) continue;
      ranks_[m->rank].host = m->hello.host;
      for (auto& n : m->hello.notes)
        if (notes.insert(n).second) std::fprintf(stderr, "dispatcher: %s\n", n.c_str());
      if (!m->hello.ok) {
        if (errors++ == 0) first_error = m->hello.error;
      } else if (report_.features.empty()) {
        report_.features = m->hello.features;
      }
    }
    if (errors) {
      stop_all();
      throw Error(first_error + (errors > 1 ? fmt::format(" (on {} ranks)", errors) : ""));
    }
  }

  void dispatch(const std::vector<Schedule::Order>& orders) {
    for (const auto& o : orders) {
      if (o.revoke_from >= 0) link_.send(o.revoke_from, Order::revoke(o.bucket));
      link_.send(o.rank, Order::render(partition_.buckets[o.bucket]));
    }
  }

  void on_result(const Message& m) {
    const Tile& tile = m.tile;
    const int id = tile.bucket.id;
    if (id < 0 || id >= schedule_.bucket_count() || !(tile.bucket == partition_.buckets[id]))
      fail(fmt::format("rank {} returned a bucket it was not given", m.rank));
    auto c = schedule_.complete(m.rank, id);
    for (int r : c.revoke_ranks) link_.send(r, Order::revoke(id));
    if (!c.accepted) return;  // a late duplicate
    report_.buckets[id] = {tile.bucket, m.rank, tile.seconds, m.start, m.end,
                           schedule_.attempts(id), tile.bad_samples, tile.cpu_seconds};
    auto& rank = ranks_[m.rank];
    rank.buckets++;
    rank.busy_seconds += tile.seconds;
    if (options_.write_frames) try {
        if (auto written = frames_.add(tile); !written.empty()) report_.outputs.push_back(written);
      } catch (const Error& e) {
        fail(e.what());
      }
    progress_.bucket_done(m.rank);
  }

  void on_failure(const Message& m) {
    if (m.bucket < 0 || m.bucket >= schedule_.bucket_count())
      fail(fmt::format("rank {} reported a failure of bucket {}, which it was not given", m.rank,
                       m.bucket));
    const Bucket& b = partition_.buckets[m.bucket];
    if (m.fatal) fail(m.error);
    if (!schedule_.fail(m.rank, m.bucket))
      fail(fmt::format("{} failed {} times; last on rank {}: {}", describe(b),
                       schedule_.attempts(m.bucket), m.rank, m.error));
    std::fprintf(stderr, "%s failed on rank %d, retrying: %s\n", describe(b).c_str(), m.rank,
                 m.error.c_str());
  }

  [[noreturn]] void fail(const std::string& why) {
    progress_.finish();
    stop_all();
    throw Error(why);
  }

  // Stops every worker and collects their farewells (engine starts, CPU time).
  void stop_all() {
    std::set<int> waiting;
    for (int r : workers_) {
      link_.send(r, Order::stop());
      waiting.insert(r);
    }
    while (!waiting.empty()) {
      auto m = link_.poll();
      if (!m || m->kind != Message::Kind::Bye) continue;  // late results of revoked buckets
      ranks_[m->rank].engine_starts = m->bye.engine_starts;
      ranks_[m->rank].cpu_seconds = m->bye.cpu_seconds;
      waiting.erase(m->rank);
    }
  }

  const Job& job_;
  const Partition& partition_;
  Link& link_;
  const Clock& clock_;
  MasterOptions options_;
  std::vector<int> workers_;
  Schedule schedule_;
  FrameAssembler frames_;
  Progress progress_;
  RunReport report_;
  std::map<int, RankRecord> ranks_;
};

}  // namespace

RunReport run_master(const Job& job, const Partition& partition, Link& link, const Clock& clock,
                     const MasterOptions& options, const FrameTap* tap) {
  return Master(job, partition, link, clock, options, tap).run();
}

}  // namespace dispatcher
