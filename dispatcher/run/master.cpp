#include "dispatcher/run/master.h"

#include "dispatcher/run/costs.h"
#include "dispatcher/run/journal.h"
#include "dispatcher/run/live_view.h"
#include "dispatcher/run/progress.h"
#include "dispatcher/run/schedule.h"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <optional>
#include <set>

namespace dispatcher {

namespace {

std::string describe(const Bucket& b) {
  return fmt::format("bucket {} (frame {}, pixels {},{}-{},{}, samples {}-{})", b.id, b.frame,
                     b.rect.x0, b.rect.y0, b.rect.x1, b.rect.y1, b.sample_begin, b.sample_end);
}

// The per-pixel costs that order the buckets: the report named by costs_from (an error when it
// cannot be read), else this job's own report from its last run when it is of the same scene.
std::optional<CostMap> load_costs(const Job& job, std::string& error) {
  if (job.schedule == SchedulePolicy::Sequential) return std::nullopt;
  std::filesystem::path path = job.costs_from;
  if (path.empty()) {
    path = job.report_base();
    path += ".report.json";
    if (!std::filesystem::exists(path)) return std::nullopt;
  }
  try {
    const auto report = CostMap::read_report(path);
    if (job.costs_from.empty() && report.at("job").value("scene", "") != job.scene.string())
      return std::nullopt;
    return CostMap::from_report(report, path.string());
  } catch (const std::exception& e) {
    if (!job.costs_from.empty()) error = std::string("key 'costs_from': ") + e.what();
    return std::nullopt;
  }
}

class Master {
public:
  Master(const Job& job, const Partition& partition, Link& link, const Clock& clock,
         const MasterOptions& options, const FrameTap* tap)
      : job_(job),
        partition_(partition),
        link_(link),
        clock_(clock),
        options_(options),
        workers_(link.workers()),
        buckets_(partition.buckets),
        costs_(load_costs(job, costs_error_)),
        schedule_(int(partition.buckets.size()), workers_, job.prefetch, job.retries + 1, plan()),
        frames_(job, partition, tap),
        progress_(schedule_.bucket_count(), options.progress) {
    report_.job = job;
    report_.partition = partition;
    report_.ranks = options.mpi_ranks;
    report_.buckets.resize(partition.buckets.size());
    bucket_failures_.resize(partition.buckets.size());
    for (int r : workers_) ranks_[r].rank = r;
  }

  // Algorithm 1.
  RunReport run() {
    const double start = start_ = clock_.now(), cpu_start = process_cpu_seconds();
    for (int r : workers_) last_heard_[r] = start;
    collect_hellos();  // every rank prepares its engine first: a bad scene fails before any bucket
    if (!costs_error_.empty()) fail(costs_error_);
    resume();  // what an earlier run finished is not rendered again
    rendering_since_ = clock_.now() - start_time();
    schedule_.set_time(clock_.now());
    for (int r : workers_) dispatch(schedule_.fill(r));  // give each rank its first buckets
    while (!schedule_.finished()) {
      auto m = link_.poll();  // wait for a finished bucket
      schedule_.set_time(clock_.now());
      housekeeping();  // the journal's flush, ranks gone silent, the live page
      if (!m) {
        if (link_.idle()) fail("no rank can finish the job: nothing is left in flight");
        continue;
      }
      heard(m->rank);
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
    report_.frames_seconds = clock_.now() - start_time();
    watch("done", {}, true);
    stop_all();              // "stop"
    if (options_.journal) {  // every frame is written
      report_.journal_seconds = options_.journal->seconds();
      options_.journal->remove();
    }
    report_.wall_seconds = clock_.now() - (options_.epoch >= 0 ? options_.epoch : start);
    report_.master_cpu_seconds = process_cpu_seconds() - cpu_start;
    for (auto& [r, rec] : ranks_) report_.workers.push_back(rec);
    progress_.nodes(report_.workers);
    return std::move(report_);
  }

private:
  // The schedule's policy, the buckets' predicted costs (from the cost map, else their pixels
  // times samples), their frames, and how a bucket is cut at the tail.
  ScheduleOptions plan() {
    ScheduleOptions o;
    o.policy = job_.schedule;
    o.take_queued = !partition_.starts_queued;
    std::map<int, int> frame_index;
    for (int f : job_.frames) frame_index.emplace(f, int(frame_index.size()));
    for (const Bucket& b : buckets_) {
      predicted_.push_back(predict(b));
      o.group.push_back(frame_index.count(b.frame) ? frame_index[b.frame] : 0);
    }
    o.cost = predicted_;
    o.split = [this](int b, int first) {
      std::vector<double> costs;
      if (first != int(buckets_.size())) return costs;
      for (const Bucket& p : split_bucket(buckets_[b], partition_.block_grid, first)) {
        buckets_.push_back(p);
        costs.push_back(costs_ ? predict(p)
                               : predicted_[b] * double(p.rect.area()) /
                                     double(buckets_[b].rect.area()));
        predicted_.push_back(costs.back());
      }
      report_.buckets.resize(buckets_.size());
      report_.buckets[b].parts = int(costs.size());
      return costs;
    };
    return o;
  }

  double predict(const Bucket& b) const {
    return costs_ ? costs_->cost(b, job_.width, job_.height)
                  : double(b.rect.area()) * double(b.samples());
  }

  // The next frame's bucket on the same tile learns this one's cost (in the predictions' unit).
  void learn(int id, const Tile& tile) {
    const double measured = tile.cpu_seconds > 0 ? tile.cpu_seconds : tile.seconds;
    if (!(measured > 0) || schedule_.parent(id) >= 0) return;
    predicted_sum_ += predicted_[id], measured_sum_ += measured;
    const size_t frames = job_.frames.size(), n = partition_.buckets.size();
    if (frames < 2 || n % frames || job_.schedule == SchedulePolicy::Sequential) return;
    const size_t next = size_t(id) + n / frames;
    if (next < n && buckets_[next].rect == buckets_[id].rect)
      schedule_.predict(int(next), measured * predicted_sum_ / measured_sum_);
  }

  void collect_hellos() {
    std::string first_error;
    int errors = 0;
    std::set<std::string> notes;
    for (std::set<int> waiting(workers_.begin(), workers_.end()); !waiting.empty();) {
      auto m = link_.poll();
      watch("starting");
      if (m) heard(m->rank);
      if (!m || m->kind != Message::Kind::Hello || !waiting.erase(m->rank)) continue;
      ranks_[m->rank].host = m->hello.host;
      ranks_[m->rank].cores = m->hello.cores;
      ranks_[m->rank].load_start = m->hello.load_average;
      ranks_[m->rank].ready_seconds = clock_.now() - start_time();
      for (auto& n : m->hello.notes)
        if (notes.insert(n).second) {
          std::fprintf(stderr, "dispatcher: %s\n", n.c_str());
          report_.notes.push_back(n);
        }
      if (!m->hello.ok) {
        if (errors++ == 0)
          first_error =
              fmt::format("rank {} on host {}: {}", m->rank, m->hello.host, m->hello.error);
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
      link_.send(o.rank, Order::render(buckets_[o.bucket]));
    }
  }

  // What is wrong with a result, or empty: an untrusted result is never merged.
  std::string check(const Message& m) const {
    const Tile& t = m.tile;
    const int id = t.bucket.id;
    if (id < 0 || id >= int(buckets_.size()) || !(t.bucket == buckets_[id]))
      return "a bucket it was not given";
    if (!options_.write_frames) return {};  // a simulation: no pixels
    if (t.channels != 3 && t.channels != 4)
      return fmt::format("{} channels for bucket {}", t.channels, id);
    if (t.pixels.size() != std::size_t(t.bucket.rect.area()) * std::size_t(t.channels))
      return fmt::format("{} values for bucket {} of {} pixels x {} channels", t.pixels.size(), id,
                         t.bucket.rect.area(), t.channels);
    return {};
  }

  void on_result(const Message& m) {
    if (auto wrong = check(m); !wrong.empty()) {
      ++report_.rejected_results;
      const int id = m.tile.bucket.id;
      std::fprintf(stderr, "dispatcher: rank %d returned %s: rejected\n", m.rank, wrong.c_str());
      if (id >= 0 && id < schedule_.bucket_count() && !schedule_.done(id)) {
        Message failed(Message::Kind::Failed);
        failed.rank = m.rank, failed.bucket = id, failed.error = "returned " + wrong;
        on_failure(failed);
      }
      return;
    }
    const Tile& tile = m.tile;
    const int id = tile.bucket.id;
    auto c = schedule_.complete(m.rank, id);
    for (int r : c.revoke_ranks) link_.send(r, Order::revoke(id));
    auto& rank = ranks_[m.rank];
    rank.busy_seconds += tile.seconds;
    rank.transfer_seconds += std::max(0.0, clock_.now() - start_time() - m.end);
    if (!c.accepted) return dropped(m);  // rendered twice: the first result won
    rank.buckets++;
    if (const int whole = schedule_.parent(id); whole >= 0) {
      report_.buckets[id] = record(m, schedule_.attempts(id));
      report_.buckets[id].part_of = whole;
      if (auto assembled = assemble(m, whole, c.whole == whole)) merge(*assembled, whole);
      return;
    }
    learn(id, tile);
    merge(m, id);
  }

  // A part's pixels go into its whole bucket's tile; the whole, once every part is in.
  std::optional<Message> assemble(const Message& part, int whole, bool last) {
    auto [it, fresh] = parts_.try_emplace(whole, Message::Kind::Result);
    Message& w = it->second;
    const Tile& t = part.tile;
    const Bucket& b = buckets_[whole];
    if (fresh) {
      w.rank = part.rank, w.bucket = whole, w.start = part.start, w.end = part.end;
      w.tile.bucket = b, w.tile.channels = t.channels, w.tile.encoding = t.encoding;
      if (options_.write_frames) w.tile.pixels.assign(size_t(b.rect.area()) * t.channels, 0.f);
    }
    w.start = std::min(w.start, part.start), w.end = std::max(w.end, part.end);
    w.tile.seconds += t.seconds, w.tile.cpu_seconds += t.cpu_seconds;
    w.tile.bad_samples += t.bad_samples;
    if (options_.write_frames) {
      if (t.channels != w.tile.channels || t.encoding != w.tile.encoding)
        fail(fmt::format("the parts of {} differ in channels or encoding", describe(b)));
      const Rect& r = t.bucket.rect;
      for (int y = r.y0; y < r.y1; ++y)
        std::copy_n(t.pixels.begin() + long(y - r.y0) * r.width() * t.channels,
                    size_t(r.width()) * t.channels,
                    w.tile.pixels.begin() +
                        (long(y - b.rect.y0) * b.rect.width() + (r.x0 - b.rect.x0)) * t.channels);
    }
    if (!last) return std::nullopt;
    Message done = std::move(w);
    parts_.erase(it);
    return done;
  }

  // An accepted whole bucket: the journal, the report, its frame, the progress line.
  void merge(const Message& m, int id) {
    try {  // on disk before it counts
      if (options_.journal) options_.journal->append(m);
    } catch (const Error& e) {
      fail(e.what());
    }
    const int parts = report_.buckets[id].parts;
    accept(m, schedule_.attempts(id));
    if (schedule_.attempts(id) == 0) {  // cut in parts: their records hold the time
      report_.buckets[id].seconds = report_.buckets[id].cpu_seconds = 0;
      report_.buckets[id].parts = parts;
    }
    progress_.bucket_done(m.rank);
  }

  void dropped(const Message& m) {
    ++report_.duplicate_results;
    auto& rank = ranks_[m.rank];
    ++rank.dropped;
    rank.dropped_seconds += m.tile.seconds;
    report_.dropped.push_back(record(m, schedule_.attempts(m.tile.bucket.id)));
  }

  BucketRecord record(const Message& m, int attempts) const {
    const Tile& t = m.tile;
    return {t.bucket, m.rank, t.seconds, m.start, m.end, attempts, t.bad_samples, t.cpu_seconds};
  }

  // Records a result and adds it to its frame (writing the frame when it is complete).
  void accept(const Message& m, int attempts) {
    const Tile& tile = m.tile;
    report_.buckets[tile.bucket.id] = record(m, attempts);
    if (!options_.write_frames) return;
    if (options_.live) options_.live->add_tile(tile);
    try {
      if (auto written = frames_.add(tile); !written.empty()) {
        report_.outputs.push_back(written);
        if (options_.journal) options_.journal->frame_written(tile.bucket.frame);
      }
    } catch (const Error& e) {
      fail(e.what());
    }
  }

  // Buckets an earlier run finished: merged from its journal, never rendered again; frames it
  // wrote are skipped whole.
  void resume() {
    const std::set<int> written(options_.frames_done.begin(), options_.frames_done.end());
    for (const auto& b : partition_.buckets)
      if (written.count(b.frame)) {
        schedule_.mark_done(b.id);
        report_.buckets[b.id].bucket = b;
        report_.buckets[b.id].rank = -1;
      }
    for (const Message& m : options_.resumed) {
      const int id = m.tile.bucket.id;
      if (!check(m).empty() || schedule_.done(id)) continue;
      schedule_.mark_done(id);
      ++report_.resumed_buckets;
      accept(m, 0);
      report_.buckets[id].rank = -1;  // from the journal
      progress_.bucket_done(-1);
    }
  }

  void heard(int rank) {
    if (rank >= 0) last_heard_[rank] = clock_.now();
  }

  void housekeeping() {
    const double now = clock_.now();
    if (options_.journal) try {
        options_.journal->tick(now);
      } catch (const Error& e) {
        fail(e.what());
      }
    watch("rendering");
    if (now - last_check_ < 0.5) return;
    last_check_ = now;
    for (int r : workers_) {
      if (lost_.count(r) || now - last_heard_[r] <= job_.rank_timeout) continue;
      lose(r, now);
    }
  }

  // A rank gone silent: its buckets go to the others; the job goes on without it.
  void lose(int rank, double now) {
    lost_.insert(rank);
    if (options_.peers_lost) *options_.peers_lost = true;
    RankExit e{rank, ranks_[rank].host, now - start_time(), schedule_.remove_rank(rank),
               fmt::format("no word for {:.0f} s (rank_timeout)", now - last_heard_[rank])};
    std::fprintf(stderr, "dispatcher: rank %d (%s) lost: %s; its %zu bucket(s) go to the others\n",
                 rank, e.host.c_str(), e.reason.c_str(), e.held.size());
    report_.lost_ranks.push_back(e);
    if (schedule_.active_count() == 0) fail("every rank was lost or blocklisted" + last_errors());
    dispatch(schedule_.fill_hungry());
  }

  double start_time() const { return options_.epoch >= 0 ? options_.epoch : start_; }

  std::string last_errors() const {
    std::string s;
    for (auto& e : recent_errors_) s += "\n  " + e;
    return s.empty() ? s : "; the last errors:" + s;
  }

  void on_failure(const Message& m) {
    if (m.bucket < 0 || m.bucket >= schedule_.bucket_count())
      fail(fmt::format("rank {} reported a failure of bucket {}, which it was not given", m.rank,
                       m.bucket));
    const Bucket& b = buckets_[m.bucket];
    if (m.fatal) fail(m.error);
    ++bucket_failures_[m.bucket];
    report_.failures.push_back(
        {m.bucket, b.frame, m.rank, ranks_[m.rank].host, clock_.now() - start_time(), m.error});
    recent_errors_.push_back(fmt::format("rank {}: {}", m.rank, m.error));
    if (recent_errors_.size() > 3) recent_errors_.erase(recent_errors_.begin());
    if (!schedule_.fail(m.rank, m.bucket))
      fail(fmt::format("{} failed {} times; last on rank {}: {}", describe(b),
                       schedule_.attempts(m.bucket), m.rank, m.error));
    std::fprintf(stderr, "%s failed on rank %d, retrying: %s\n", describe(b).c_str(), m.rank,
                 m.error.c_str());
    if (++failures_[m.rank] >= job_.max_rank_failures && schedule_.active(m.rank)) {
      RankExit e{m.rank, ranks_[m.rank].host, clock_.now() - start_time(),
                 schedule_.remove_rank(m.rank),
                 fmt::format("{} failed buckets; the last: {}", failures_[m.rank], m.error)};
      std::fprintf(stderr, "dispatcher: rank %d (%s) blocklisted for this job: %s\n", m.rank,
                   e.host.c_str(), e.reason.c_str());
      report_.blocklisted.push_back(e);
      if (schedule_.active_count() == 0) fail("every rank was blocklisted" + last_errors());
    }
  }

  [[noreturn]] void fail(const std::string& why) {
    progress_.finish();
    watch("failed", why, true);
    stop_all();
    throw Error(why);
  }

  // The live page's snapshot, when one is due: every bucket's state, one row per rank. The
  // bucket a rank renders is the first it holds: it renders them in the order they were sent.
  void watch(const char* phase, const std::string& error = {}, bool last = false) {
    const double now = clock_.now();
    if (!options_.live || (!last && !options_.live->due(now))) return;
    LiveStatus s;
    s.phase = phase, s.error = error;
    s.elapsed = now - start_time();
    s.rendering_since = rendering_since_;
    s.resumed = report_.resumed_buckets;
    s.outputs = report_.outputs;
    const int n = schedule_.bucket_count();
    s.states.assign(n, BucketState::Queued);
    s.ranks.assign(n, -1);
    s.attempts.resize(n);
    for (int b = 0; b < n; ++b) {
      s.attempts[b] = schedule_.attempts(b);
      if (schedule_.done(b)) {
        s.states[b] = s.attempts[b] > 1 ? BucketState::Retried : BucketState::Done;
        s.ranks[b] = report_.buckets[b].rank;
      } else if (bucket_failures_[b] > 0) {
        s.states[b] = BucketState::Failed;
      }
    }
    for (auto& [r, rec] : ranks_) {
      LiveRank row;
      row.rank = r, row.host = rec.host, row.ready_seconds = rec.ready_seconds;
      row.buckets = rec.buckets, row.busy_seconds = rec.busy_seconds;
      const auto& held = schedule_.held(r);
      row.held = int(held.size());
      row.current = held.empty() ? -1 : held.front();
      for (size_t i = 0; i < held.size(); ++i) {
        s.states[held[i]] = i == 0 ? BucketState::Rendering : BucketState::Held;
        s.ranks[held[i]] = r;
      }
      row.failures = failures_.count(r) ? failures_.at(r) : 0;
      for (const RankExit& e : report_.lost_ranks)
        if (e.rank == r) row.left = "lost", row.reason = e.reason;
      for (const RankExit& e : report_.blocklisted)
        if (e.rank == r) row.left = "blocklisted", row.reason = e.reason;
      s.workers.push_back(std::move(row));
    }
    options_.live->publish(std::move(s), now, last);
  }

  // Stops every worker and collects their farewells (engine starts, CPU time).
  // Lost ranks are not waited for, and a rank that dies now is not waited for past rank_timeout.
  void stop_all() {
    std::set<int> waiting;
    for (int r : workers_) {
      if (lost_.count(r)) continue;
      link_.send(r, Order::stop(!lost_.empty()));
      waiting.insert(r);
    }
    const double since = clock_.now();
    while (!waiting.empty() && clock_.now() - since <= job_.rank_timeout) {
      auto m = link_.poll();
      if (!m) {
        if (link_.idle()) break;  // nothing can arrive any more (a simulation)
        continue;
      }
      if (m->kind == Message::Kind::Result && m->tile.bucket.id >= 0 &&
          m->tile.bucket.id < int(buckets_.size())) {  // a copy that came second
        auto& rank = ranks_[m->rank];
        rank.busy_seconds += m->tile.seconds;
        dropped(*m);
      }
      if (m->kind != Message::Kind::Bye) continue;
      ranks_[m->rank].engine_starts = m->bye.engine_starts;
      ranks_[m->rank].cpu_seconds = m->bye.cpu_seconds;
      ranks_[m->rank].load_end = m->bye.load_average;
      ranks_[m->rank].peak_rss_bytes = m->bye.peak_rss_bytes;
      ranks_[m->rank].engine_peak_rss_bytes = m->bye.engine_peak_rss_bytes;
      ranks_[m->rank].cancelled_buckets = m->bye.cancelled_buckets;
      waiting.erase(m->rank);
    }
  }

  const Job& job_;
  const Partition& partition_;
  Link& link_;
  const Clock& clock_;
  MasterOptions options_;
  std::vector<int> workers_;
  std::vector<Bucket> buckets_;  // the partition's, then the parts of buckets cut at the tail
  std::string costs_error_;
  std::optional<CostMap> costs_;
  std::vector<double> predicted_;  // by bucket
  double predicted_sum_ = 0, measured_sum_ = 0;
  std::map<int, Message> parts_;  // whole buckets being assembled from their parts
  Schedule schedule_;
  FrameAssembler frames_;
  Progress progress_;
  RunReport report_;
  std::map<int, RankRecord> ranks_;
  std::map<int, double> last_heard_;
  std::map<int, int> failures_;
  std::vector<int> bucket_failures_;  // by bucket: how often it failed
  double rendering_since_ = -1;       // since the job's start: when buckets were first handed out
  std::set<int> lost_;
  std::vector<std::string> recent_errors_;
  double start_ = 0, last_check_ = 0;
};

}  // namespace

RunReport run_master(const Job& job, const Partition& partition, Link& link, const Clock& clock,
                     const MasterOptions& options, const FrameTap* tap) {
  return Master(job, partition, link, clock, options, tap).run();
}

}  // namespace dispatcher
