#include "dispatcher/simulate/simulate.h"

#include "dispatcher/core/errors.h"
#include "dispatcher/run/master.h"
#include "dispatcher/simulate/simulated_link.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>

namespace dispatcher {
using nlohmann::json;

namespace {

// Per-pixel cost (CPU seconds for all samples at speed 1) as a summed-area table, so that any
// rectangle's cost is four lookups.
struct CostMap {
  int width = 0, height = 0, spp = 1;
  std::vector<double> sat;  // (width+1) x (height+1)
  double at(int x, int y) const { return sat[size_t(y) * (width + 1) + x]; }
  double rect(int x0, int y0, int x1, int y1) const {
    return at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
  }
};

CostMap cost_map(const json& report, const std::string& where) {
  CostMap m;
  const json& job = report.at("job");
  m.width = job.at("width"), m.height = job.at("height"), m.spp = job.at("spp");
  std::vector<double> pixel(size_t(m.width) * m.height, 0.0);
  for (const json& b : report.at("buckets")) {
    const auto r = b.at("rect").get<std::vector<int>>();
    const double cpu = b.value("cpu_seconds", 0.0), wall = b.at("seconds").get<double>();
    const double cost = cpu > 0 ? cpu : wall;
    const long long area = (long long)(r[2] - r[0]) * (r[3] - r[1]);
    if (r.size() != 4 || area <= 0 || r[0] < 0 || r[1] < 0 || r[2] > m.width || r[3] > m.height)
      throw Error(where + ": a bucket whose rectangle is not inside the frame");
    for (int y = r[1]; y < r[3]; ++y)
      for (int x = r[0]; x < r[2]; ++x) pixel[size_t(y) * m.width + x] += cost / double(area);
  }
  m.sat.assign(size_t(m.width + 1) * (m.height + 1), 0.0);
  for (int y = 0; y < m.height; ++y) {
    double row = 0;
    for (int x = 0; x < m.width; ++x) {
      row += pixel[size_t(y) * m.width + x];
      m.sat[size_t(y + 1) * (m.width + 1) + x + 1] = m.sat[size_t(y) * (m.width + 1) + x + 1] + row;
    }
  }
  return m;
}

}  // namespace

SimulateResult simulate(const SimulateOptions& o) {
  std::ifstream in(o.report);
  if (!in) throw Error(o.report.string() + ": cannot read the report");
  json report;
  try {
    report = json::parse(in);
  } catch (const json::exception& e) {
    throw Error(fmt::format("{}: not a report: {}", o.report.string(), e.what()));
  }
  const std::string where = o.report.string();
  CostMap costs;
  Job job;
  try {
    costs = cost_map(report, where);
    const json& j = report.at("job");
    job.width = o.width ? o.width : costs.width;
    job.height = o.height ? o.height : costs.height;
    job.spp = costs.spp;
    job.frames = j.at("frames").get<std::vector<int>>();
    const std::string kind = o.bucket.empty() ? j.at("bucket").get<std::string>() : o.bucket;
    if (kind == "tiles") job.bucket = BucketKind::Tiles;
    else if (kind == "samples") job.bucket = BucketKind::Samples;
    else if (kind == "frames") job.bucket = BucketKind::Frames;
    else throw Error(fmt::format("--bucket: '{}' is not tiles, samples or frames", kind));
    job.bucket_size = o.bucket_size ? o.bucket_size
                      : job.bucket == BucketKind::Samples ? j.at("samples_per_bucket").get<int>()
                                                          : j.at("tile_size").get<int>();
    job.prefetch = o.prefetch ? o.prefetch : j.at("prefetch").get<int>();
  } catch (const json::exception& e) {
    throw Error(fmt::format("{}: a report without what the simulation needs: {}", where, e.what()));
  }
  job.rank_timeout = 1e12;  // virtual ranks only die when told to
  job.retries = 2;
  Capabilities caps;
  caps.sample_ranges = true;
  const Partition part = partition(job, caps);

  std::vector<double> speeds = o.speeds;
  const int ranks = o.ranks ? o.ranks : speeds.empty() ? int(report.at("workers").size()) : int(speeds.size());
  if (ranks < 1) throw Error("--ranks: at least one worker rank");
  if (speeds.empty()) speeds.assign(size_t(ranks), 1.0);
  if (int(speeds.size()) != ranks)
    throw Error(fmt::format("--speeds: {} speeds for {} ranks", speeds.size(), ranks));
  double startup = o.startup;
  if (startup < 0) {  // the recorded ranks' mean time to their hello
    double sum = 0;
    int n = 0;
    for (const json& w : report.at("workers")) sum += w.value("ready_seconds", 0.0), ++n;
    startup = n ? sum / n : 0;
  }
  std::vector<SimulatedRank> sim;
  double speed_sum = 0;
  for (int r = 1; r <= ranks; ++r) {
    SimulatedRank s;
    s.rank = r, s.speed = speeds[size_t(r - 1)], s.startup = startup, s.per_bucket = o.per_bucket;
    speed_sum += s.speed;
    sim.push_back(s);
  }
  // A bucket's cost: its pixels' cost at the recorded resolution, scaled to the new one, times
  // its share of the samples.
  const double sx = double(costs.width) / job.width, sy = double(costs.height) / job.height;
  auto cost = [&](const Bucket& b) {
    auto X = [&](int x) { return std::clamp(int(std::lround(x * sx)), 0, costs.width); };
    auto Y = [&](int y) { return std::clamp(int(std::lround(y * sy)), 0, costs.height); };
    const double area_scale = 1.0 / (sx * sy);
    return costs.rect(X(b.rect.x0), Y(b.rect.y0), X(b.rect.x1), Y(b.rect.y1)) * area_scale *
           double(b.samples()) / double(costs.spp);
  };
  double total = 0;
  for (const auto& b : part.buckets) total += cost(b);

  VirtualClock clock;
  SimulatedNetwork net{o.latency, o.bandwidth, o.master_cost};
  SimulatedLink link(sim, net, cost, clock);
  MasterOptions mo;
  mo.progress = false, mo.write_frames = false, mo.epoch = 0;
  const RunReport run = run_master(job, part, link, clock, mo);

  SimulateResult res;
  res.ranks = ranks;
  res.buckets = int(part.buckets.size());
  res.tile_size = part.tile_size;
  res.total_cost = total;
  res.makespan = run.wall_seconds;
  res.ideal = total / speed_sum + startup;
  res.efficiency = res.makespan > 0 ? res.ideal / res.makespan : 0;
  std::map<int, double> last_end;
  for (const auto& b : run.buckets) {
    res.buckets_per_rank[b.rank]++;
    last_end[b.rank] = std::max(last_end[b.rank], b.end);
  }
  double first_idle = res.makespan;
  for (int r = 1; r <= ranks; ++r) {
    res.busy_per_rank[r] = link.busy_seconds(r);
    first_idle = std::min(first_idle, last_end.count(r) ? last_end[r] : 0.0);
  }
  res.idle_tail = res.makespan - first_idle;
  return res;
}

int run_simulate(const SimulateOptions& o) {
  const SimulateResult r = simulate(o);
  if (o.json) {
    json per = json::object();
    for (auto& [rank, n] : r.buckets_per_rank) per[std::to_string(rank)] = n;
    std::printf("%s\n", json{{"makespan_seconds", r.makespan},
                             {"ideal_seconds", r.ideal},
                             {"efficiency", r.efficiency},
                             {"idle_tail_seconds", r.idle_tail},
                             {"total_cost_seconds", r.total_cost},
                             {"ranks", r.ranks},
                             {"buckets", r.buckets},
                             {"tile_size", r.tile_size},
                             {"buckets_per_rank", per}}
                            .dump(2)
                            .c_str());
    return 0;
  }
  std::printf("%d ranks, %d buckets (tile %d px): makespan %.3f s, ideal %.3f s, efficiency %.3f, "
              "idle tail %.3f s\n",
              r.ranks, r.buckets, r.tile_size, r.makespan, r.ideal, r.efficiency, r.idle_tail);
  return 0;
}

}  // namespace dispatcher
