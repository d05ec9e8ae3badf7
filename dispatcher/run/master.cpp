#include "dispatcher/run/master.h"

#include "dispatcher/run/film.h"
#include "dispatcher/run/progress.h"
#include "dispatcher/run/schedule.h"
#include "dispatcher/run/worker.h"

#include <map>
#include <memory>
#include <set>

namespace dispatcher {

namespace {

std::string describe(const Bucket& b) {
  return "bucket " + std::to_string(b.id) + " (frame " + std::to_string(b.frame) + ", pixels " +
         std::to_string(b.rect.x0) + "," + std::to_string(b.rect.y0) + "-" +
         std::to_string(b.rect.x1) + "," + std::to_string(b.rect.y1) + ", samples " +
         std::to_string(b.sample_begin) + "-" + std::to_string(b.sample_end) + ")";
}

// Stops every worker and collects their farewells (engine starts, CPU time).
void stop_all(Link& link, std::map<int, RankRecord>& ranks) {
  std::set<int> waiting;
  for (int r : link.workers()) {
    link.send_stop(r);
    waiting.insert(r);
  }
  while (!waiting.empty()) {
    auto m = link.poll();
    if (!m || m->kind != Message::Kind::Bye) continue;  // late results of revoked buckets
    ranks[m->rank].engine_starts = m->bye.engine_starts;
    ranks[m->rank].cpu_seconds = m->bye.cpu_seconds;
    waiting.erase(m->rank);
  }
}

}  // namespace

RunReport run_master(const Job& job, const Partition& partition, Link& link, int mpi_ranks,
                     double epoch, const FrameTap* tap) {
  const double cpu_start = process_cpu_seconds();
  RunReport report;
  report.job = job;
  report.partition = partition;
  report.ranks = mpi_ranks;

  const auto workers = link.workers();
  std::map<int, RankRecord> ranks;
  for (int r : workers) ranks[r].rank = r;

  // Every rank prepares its engine first: a bad scene fails here, before any bucket.
  std::string first_error;
  int errors = 0;
  std::set<std::string> notes;
  for (std::set<int> waiting(workers.begin(), workers.end()); !waiting.empty();) {
    auto m = link.poll();
    if (!m || m->kind != Message::Kind::Hello) continue;
    waiting.erase(m->rank);
    ranks[m->rank].host = m->hello.host;
    for (auto& n : m->hello.notes)
      if (notes.insert(n).second) std::fprintf(stderr, "dispatcher: %s\n", n.c_str());
    if (!m->hello.ok) {
      if (errors++ == 0) first_error = m->hello.error;
    } else if (report.features.empty()) {
      report.features = m->hello.features;
    }
  }
  if (errors) {
    stop_all(link, ranks);
    throw Error(first_error + (errors > 1 ? " (on " + std::to_string(errors) + " ranks)" : ""));
  }

  // Films are made when a frame's first bucket arrives and dropped once the frame is written.
  std::map<int, std::vector<Bucket>> frame_buckets;
  for (auto& b : partition.buckets) frame_buckets[b.frame].push_back(b);
  std::map<int, std::unique_ptr<Film>> films;

  Schedule schedule(int(partition.buckets.size()), workers, job.prefetch, job.retries + 1);
  report.buckets.resize(partition.buckets.size());
  Progress progress(schedule.bucket_count(), true);

  auto send_orders = [&](int rank) {
    for (auto& o : schedule.fill(rank)) {
      if (o.revoke_from >= 0) link.send_revoke(o.revoke_from, o.bucket);
      link.send_bucket(o.rank, partition.buckets[o.bucket]);
    }
  };
  for (int r : workers) send_orders(r);

  auto fail = [&](const std::string& why) {
    progress.finish();
    stop_all(link, ranks);
    throw Error(why);
  };

  while (!schedule.finished()) {
    auto m = link.poll();
    if (!m) continue;
    if (m->kind == Message::Kind::Result) {
      const Tile& tile = m->tile;
      int id = tile.bucket.id;
      if (id < 0 || id >= schedule.bucket_count() || !(tile.bucket == partition.buckets[id]))
        fail("rank " + std::to_string(m->rank) + " returned a bucket it was not given");
      auto c = schedule.complete(m->rank, id);
      for (int r : c.revoke_ranks) link.send_revoke(r, id);
      if (c.accepted) {
        auto& rec = report.buckets[id];
        rec = {tile.bucket, m->rank, tile.seconds, m->start, m->end, schedule.attempts(id),
               tile.bad_samples};
        ranks[m->rank].buckets++;
        ranks[m->rank].busy_seconds += tile.seconds;
        int f = tile.bucket.frame;
        auto& film = films[f];
        if (!film)
          film = std::make_unique<Film>(job.width, job.height, tile.channels, frame_buckets[f],
                                        tap ? tap->prefix_samples : std::vector<int>{});
        try {
          film->add(tile);
          if (film->complete()) {
            auto path = job.output_for_frame(f);
            write_image(path, job.width, job.height, film->channels(), film->pixels(),
                        job.bit_depth, film->encoding(), job.display ? &*job.display : nullptr);
            report.outputs.push_back(path.string());
            if (tap && tap->frame_done) tap->frame_done(f, *film);
            films.erase(f);
          }
        } catch (const Error& e) {
          fail(e.what());
        }
        progress.bucket_done(m->rank);
      }
    } else if (m->kind == Message::Kind::Failed) {
      const Bucket& b = partition.buckets.at(m->bucket);
      if (m->fatal) fail(m->error);
      if (!schedule.fail(m->rank, m->bucket))
        fail(describe(b) + " failed " + std::to_string(schedule.attempts(m->bucket)) +
             " times; last on rank " + std::to_string(m->rank) + ": " + m->error);
      std::fprintf(stderr, "%s failed on rank %d, retrying: %s\n", describe(b).c_str(), m->rank,
                   m->error.c_str());
    } else {
      continue;
    }
    for (int r : workers) send_orders(r);
  }
  progress.finish();
  stop_all(link, ranks);

  report.wall_seconds = now_seconds() - epoch;
  report.master_cpu_seconds = process_cpu_seconds() - cpu_start;
  for (auto& [r, rec] : ranks) report.workers.push_back(rec);
  return report;
}

}  // namespace dispatcher
