#include "dispatcher/simulate/simulate.h"

#include "dispatcher/core/errors.h"
#include "dispatcher/run/costs.h"
#include "dispatcher/run/master.h"
#include "dispatcher/simulate/simulated_link.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

namespace dispatcher {
using nlohmann::json;

namespace {

// The recorded job, changed as the options say.
Job simulated_job(const SimulateOptions& o, const json& report, const CostMap& costs) {
  Job job;
  const std::string where = o.report.string();
  try {
    const json& j = report.at("job");
    job.width = o.width ? o.width : costs.width();
    job.height = o.height ? o.height : costs.height();
    job.spp = costs.spp();
    job.frames = j.at("frames").get<std::vector<int>>();
    const std::string kind = o.bucket.empty() ? j.at("bucket").get<std::string>() : o.bucket;
    if (kind == "tiles")
      job.bucket = BucketKind::Tiles;
    else if (kind == "samples")
      job.bucket = BucketKind::Samples;
    else if (kind == "frames")
      job.bucket = BucketKind::Frames;
    else
      throw Error(fmt::format("--bucket: '{}' is not tiles, samples or frames", kind));
    job.bucket_size = o.bucket_size                       ? o.bucket_size
                      : job.bucket == BucketKind::Samples ? j.at("samples_per_bucket").get<int>()
                                                          : j.at("tile_size").get<int>();
    job.prefetch = o.prefetch ? o.prefetch : j.at("prefetch").get<int>();
    const std::string policy = o.schedule.empty() ? j.value("schedule", "sequential") : o.schedule;
    if (!parse_policy(policy, job.schedule))
      throw Error(
          fmt::format("--schedule: '{}' is not sequential, cost, split or duplicate", policy));
  } catch (const json::exception& e) {
    throw Error(fmt::format("{}: a report without what the simulation needs: {}", where, e.what()));
  }
  job.rank_timeout = 1e12;  // virtual ranks only die when told to
  job.retries = 2;
  job.costs_from = o.report;  // the cost-ordered schedules predict from the same costs
  job.output = o.report_out;
  return job;
}

// A bucket's noise factor in one replay: log-normal with mean 1, the same for the same bucket
// (frame, rectangle, samples) however often or wherever it is rendered.
double noise_factor(const Bucket& b, unsigned seed, int replay, double sigma) {
  if (sigma <= 0) return 1;
  std::uint64_t h = 0x9e3779b97f4a7c15ull ^ (std::uint64_t(seed) << 32 | unsigned(replay));
  for (long long v :
       {(long long)b.frame, (long long)b.rect.x0, (long long)b.rect.y0, (long long)b.rect.x1,
        (long long)b.rect.y1, (long long)b.sample_begin, (long long)b.sample_end}) {
    h ^= std::uint64_t(v) + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
    h *= 0xbf58476d1ce4e5b9ull;
  }
  std::mt19937_64 rng(h);
  std::normal_distribution<double> z;
  return std::exp(sigma * z(rng) - 0.5 * sigma * sigma);
}

SimulateResult simulate_once(const SimulateOptions& o, int replay) {
  const json report = CostMap::read_report(o.report);
  const CostMap costs = CostMap::from_report(report, o.report.string());
  const Job job = simulated_job(o, report, costs);
  Capabilities caps;
  caps.sample_ranges = true;
  const Partition part = partition(job, caps);

  std::vector<double> speeds = o.speeds.empty() ? std::vector<double>{1.0} : o.speeds;
  const int ranks = o.ranks           ? o.ranks
                    : o.speeds.size() ? int(o.speeds.size())
                                      : int(report.at("workers").size());
  if (ranks < 1) throw Error("--ranks: at least one worker rank");
  double startup = o.startup;
  if (startup < 0) {  // the recorded ranks' mean time to their hello
    double sum = 0;
    int n = 0;
    for (const json& w : report.at("workers")) sum += w.value("ready_seconds", 0.0), ++n;
    startup = n ? sum / n : 0;
  }
  // Blender renders a cancelled copy to its end (stopping it costs a new process).
  const bool cancels = report.at("job").value("engine", "builtin") != "blender";
  std::vector<SimulatedRank> sim;
  double speed_sum = 0;
  for (int r = 1; r <= ranks; ++r) {  // the speeds repeat over the ranks
    SimulatedRank s;
    s.rank = r, s.speed = speeds[size_t(r - 1) % speeds.size()], s.startup = startup,
    s.per_bucket = o.per_bucket, s.cancels = cancels;
    speed_sum += s.speed;
    sim.push_back(s);
  }
  auto recorded = [&](const Bucket& b) { return costs.cost(b, job.width, job.height); };
  auto cost = [&](const Bucket& b) {
    return recorded(b) * noise_factor(b, o.seed, replay, o.cost_noise);
  };
  double total = 0;  // the ideal is the recorded costs' (the noise has mean 1)
  for (const auto& b : part.buckets) total += recorded(b);

  VirtualClock clock;
  SimulatedNetwork net{o.latency, o.bandwidth, o.master_cost};
  SimulatedLink link(sim, net, cost, clock);
  MasterOptions mo;
  mo.progress = false, mo.write_frames = false, mo.epoch = 0, mo.mpi_ranks = ranks + 1;
  const RunReport run = run_master(job, part, link, clock, mo);
  if (!o.report_out.empty()) write_report(run);

  SimulateResult res;
  res.ranks = ranks;
  res.schedule = to_string(job.schedule);
  res.buckets = int(part.buckets.size());
  res.tile_size = part.tile_size;
  res.total_cost = total;
  res.makespan = run.frames_seconds;
  res.end = run.wall_seconds;
  res.ideal = total / speed_sum + startup;
  res.efficiency = res.makespan > 0 ? res.ideal / res.makespan : 0;
  res.master_busy = double(link.messages()) * o.master_cost;
  res.dropped = int(run.dropped.size());
  std::map<int, double> last_end;
  for (const auto& b : run.buckets) {
    if (b.parts > 0) continue;
    res.buckets_per_rank[b.rank]++;
    last_end[b.rank] = std::max(last_end[b.rank], b.end);
  }
  double first_idle = res.makespan;
  for (int r = 1; r <= ranks; ++r) {
    res.busy_per_rank[r] = link.busy_seconds(r);
    first_idle = std::min(first_idle, last_end.count(r) ? last_end[r] : 0.0);
  }
  res.idle_tail = res.makespan - first_idle;
  res.makespan_p10 = res.makespan_p90 = res.makespan;
  return res;
}

}  // namespace

SimulateResult simulate(const SimulateOptions& o) {
  if (o.replays < 1) throw Error("--replays: at least one");
  if (!(o.cost_noise >= 0 && o.cost_noise < 2))
    throw Error(fmt::format("--cost-noise: {} is not a sigma in [0, 2)", o.cost_noise));
  std::vector<SimulateResult> runs;
  for (int i = 0; i < o.replays; ++i) {
    SimulateOptions one = o;
    if (i > 0) one.report_out.clear();  // the first replay's report, if asked for
    runs.push_back(simulate_once(one, i));
  }
  std::vector<double> spans;
  for (const auto& r : runs) spans.push_back(r.makespan);
  std::sort(spans.begin(), spans.end());
  auto at = [&](double q) { return spans[std::size_t(std::lround(q * double(spans.size() - 1)))]; };
  const double median = at(0.5);
  SimulateResult res =
      *std::find_if(runs.begin(), runs.end(), [&](const auto& r) { return r.makespan == median; });
  res.replays = o.replays;
  res.makespan_p10 = at(0.1);
  res.makespan_p90 = at(0.9);
  return res;
}

int run_simulate(const SimulateOptions& o) {
  const SimulateResult r = simulate(o);
  if (o.json) {
    json per = json::object(), busy = json::object();
    for (auto& [rank, n] : r.buckets_per_rank) per[std::to_string(rank)] = n;
    for (auto& [rank, s] : r.busy_per_rank) busy[std::to_string(rank)] = s;
    std::printf("%s\n", json{{"makespan_seconds", r.makespan},
                             {"ideal_seconds", r.ideal},
                             {"end_seconds", r.end},
                             {"efficiency", r.efficiency},
                             {"idle_tail_seconds", r.idle_tail},
                             {"total_cost_seconds", r.total_cost},
                             {"master_busy_seconds", r.master_busy},
                             {"schedule", r.schedule},
                             {"ranks", r.ranks},
                             {"buckets", r.buckets},
                             {"tile_size", r.tile_size},
                             {"dropped", r.dropped},
                             {"replays", r.replays},
                             {"makespan_p10_seconds", r.makespan_p10},
                             {"makespan_p90_seconds", r.makespan_p90},
                             {"buckets_per_rank", per},
                             {"busy_per_rank", busy}}
                            .dump(2)
                            .c_str());
    return 0;
  }
  std::printf(
      "%d ranks, %d buckets (tile %d px), %s: makespan %.3f s, ideal %.3f s, "
      "efficiency %.3f, idle tail %.3f s\n",
      r.ranks, r.buckets, r.tile_size, r.schedule.c_str(), r.makespan, r.ideal, r.efficiency,
      r.idle_tail);
  if (r.replays > 1)
    std::printf("  median of %d replays; makespan 10th-90th percentile %.3f-%.3f s\n", r.replays,
                r.makespan_p10, r.makespan_p90);
  return 0;
}

}  // namespace dispatcher
