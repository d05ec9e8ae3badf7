// The master's cost per event against the number of ranks: the real master and Schedule over
// the simulated link (no pixels), 10 and 10^4 ranks, the same buckets per rank.
#include "dispatcher/run/master.h"
#include "dispatcher/simulate/simulated_link.h"

#include <chrono>
#include <cstdio>

using namespace dispatcher;

int main() {
  for (int ranks : {10, 100, 1000, 10000}) {
    Job job;
    job.width = 16 * 200, job.height = 16 * ranks / 10;  // 20 buckets per rank
    job.bucket_size = 16;
    job.prefetch = 2;
    const Partition part = partition(job, Capabilities{});
    std::vector<SimulatedRank> sim;
    for (int r = 1; r <= ranks; ++r) {
      SimulatedRank s;
      s.rank = r, s.speed = 0.5 + (r % 7) * 0.25;
      sim.push_back(s);
    }
    VirtualClock clock;
    SimulatedLink link(
        sim, {}, [](const Bucket&) { return 1.0; }, clock);
    MasterOptions options;
    options.progress = false, options.write_frames = false;
    const auto t0 = std::chrono::steady_clock::now();
    run_master(job, part, link, clock, options);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("%6d ranks: %8zu buckets, %9lld messages, %.3f s, %.2f us per message\n", ranks,
                part.buckets.size(), link.messages(), s, 1e6 * s / double(link.messages()));
  }
}
