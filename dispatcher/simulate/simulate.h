// `dispatcher simulate REPORT.json`: replays a recorded job's costs over the real master and
// Schedule (through the simulated link and a virtual clock) for another cluster: more ranks,
// other speeds, another bucket size, resolution or schedule. Costs come from the report
// (CostMap: each bucket's CPU seconds spread over its pixels), so other bucket sizes and
// resolutions can be derived. `--advise` sweeps rank counts, bucket sizes and schedules.
#pragma once

#include "dispatcher/run/report.h"

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace dispatcher {

struct SimulateOptions {
  std::filesystem::path report;
  int ranks = 0;               // worker ranks (0: as many as speeds, or as recorded)
  std::vector<double> speeds;  // relative, per worker rank, repeated over the ranks (empty: all 1)
  std::string bucket;          // tiles, samples, frames (empty: as recorded)
  int bucket_size = 0;         // 0: as recorded
  int width = 0, height = 0;   // 0: as recorded (costs scale with the pixels)
  int prefetch = 0;            // 0: as recorded
  std::string schedule;        // sequential, cost, split, duplicate (empty: as recorded)
  double latency = 50e-6;      // seconds per message
  double bandwidth = 1e9;      // bytes per second
  double master_cost = 20e-6;  // master's seconds per message it handles
  double per_bucket = 0;       // engine overhead per bucket, seconds
  double startup = -1;         // engine start-up per rank, seconds (< 0: as recorded)
  std::filesystem::path report_out;  // write the simulated run's report (and charts) here
  bool json = false;
  // Run-to-run noise: each bucket's cost times a log-normal factor of this sigma (0: the
  // recorded costs exactly), drawn per bucket and replay from `seed`; the result is the
  // replay of median makespan, with the spread over `replays` runs.
  double cost_noise = 0;
  int replays = 1;
  unsigned seed = 1;
};

struct SimulateResult {
  double makespan = 0;  // to the last bucket in (every frame written)
  double end = 0;       // to the workers' farewells (a dropped copy rendered to its end)
  double ideal = 0, efficiency = 0, idle_tail = 0, total_cost = 0;
  double master_busy = 0;  // seconds the master spent on messages (its share of the makespan)
  int ranks = 0, buckets = 0, tile_size = 0, dropped = 0;
  std::string schedule;
  std::map<int, int> buckets_per_rank;
  std::map<int, double> busy_per_rank;
  int replays = 1;
  double makespan_p10 = 0, makespan_p90 = 0;  // over the replays (the makespan when one)
};

// Throws Error for a report it cannot read or options that do not fit.
SimulateResult simulate(const SimulateOptions& options);
int run_simulate(const SimulateOptions& options);  // prints the result; returns the exit code

struct AdviseOptions {
  SimulateOptions base;                  // the cluster's speeds, the frame, the network
  int ranks_from = 16, ranks_to = 4096;  // rank counts: powers of two between (and the ends)
  std::vector<int> sizes;                // bucket sizes to try (empty: 16, 32, 64, 128 for tiles)
  std::vector<std::string> schedules;    // empty: all four
  double threshold = 0.9;                // efficiency under which adding ranks stops paying
  std::filesystem::path out;             // <out>.png and <out>.html (empty: beside the report)
};
int run_advise(const AdviseOptions& options);

}  // namespace dispatcher
