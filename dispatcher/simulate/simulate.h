// `dispatcher simulate REPORT.json`: replays a recorded job's costs over the real master and
// Schedule (through the simulated link and a virtual clock) for another cluster: more ranks,
// other speeds, another bucket size or resolution. Costs come from the report: each bucket's
// CPU seconds spread over its pixels, so other bucket sizes and resolutions can be derived.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace dispatcher {

struct SimulateOptions {
  std::filesystem::path report;
  int ranks = 0;                // worker ranks (0: as many as speeds, or as recorded)
  std::vector<double> speeds;   // relative, per worker rank (empty: all 1)
  std::string bucket;           // tiles, samples, frames (empty: as recorded)
  int bucket_size = 0;          // 0: as recorded
  int width = 0, height = 0;    // 0: as recorded (costs scale with the pixels)
  int prefetch = 0;             // 0: as recorded
  double latency = 50e-6;       // seconds per message
  double bandwidth = 1e9;       // bytes per second
  double master_cost = 20e-6;   // master's seconds per message it handles
  double per_bucket = 0;        // engine overhead per bucket, seconds
  double startup = -1;          // engine start-up per rank, seconds (< 0: as recorded)
  bool json = false;
};

struct SimulateResult {
  double makespan = 0, ideal = 0, efficiency = 0, idle_tail = 0, total_cost = 0;
  int ranks = 0, buckets = 0, tile_size = 0;
  std::map<int, int> buckets_per_rank;
  std::map<int, double> busy_per_rank;
};

// Throws Error for a report it cannot read or options that do not fit.
SimulateResult simulate(const SimulateOptions& options);
int run_simulate(const SimulateOptions& options);  // prints the result; returns the exit code

}  // namespace dispatcher
