// The master's own limit under mpirun: workers with an engine that does nothing (a tile of
// float RGBA zeros at once), so every second goes to receiving, merging and answering. Prints
// buckets per second and microseconds per bucket for tiles of 16 to 128 pixels.
//   mpirun -np N bench_master_mpi [BUCKETS_PER_SIZE]
#include "dispatcher/core/clock.h"
#include "dispatcher/mpi/communicator.h"
#include "dispatcher/run/master.h"
#include "dispatcher/run/worker.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

using namespace dispatcher;

namespace {

class NoEngine final : public Engine {
public:
  Capabilities capabilities(const EngineJob&) const override { return {true, 0, 4}; }
  void prepare(const EngineJob&, const Resources&) override {}
  Tile render(const Bucket& b) override {
    Tile t;
    t.channels = 4;
    t.pixels.assign(size_t(b.rect.area()) * 4, 0.f);
    return t;
  }
};

}  // namespace

int main(int argc, char** argv) {
  MpiSession session(argc, argv);
  Communicator comm = Communicator::world().duplicate();
  const int wanted = argc > 1 ? std::atoi(argv[1]) : 4000;
  const auto dir =
      std::filesystem::temp_directory_path() / ("bench_master_" + std::to_string(getpid()));
  if (comm.rank() == 0) {
    std::filesystem::create_directories(dir);
    std::printf("%d worker ranks, float RGBA tiles, the master's own limit\n", comm.size() - 1);
    std::printf("%5s %8s %10s %12s %12s %10s\n", "tile", "buckets", "seconds", "buckets/s",
                "us/bucket", "MB/s");
  }
  for (int tile : {16, 32, 64, 128}) {
    Job job;
    job.bucket_size = tile;
    // Frames of 20 x 10 tiles, merged into their films and written (as the master does).
    job.width = tile * 20, job.height = tile * 10;
    job.frames.clear();
    for (int f = 1; f <= std::max(1, wanted / 200); ++f) job.frames.push_back(f);
    job.spp = 1;
    job.prefetch = 2;
    job.output = dir / ("t" + std::to_string(tile) + "_####.png");
    NoEngine engine;
    EngineJob ej;
    ej.width = job.width, ej.height = job.height, ej.frames = job.frames;
    const Partition part = partition(job, engine.capabilities(ej));
    comm.barrier();
    const double epoch = now_seconds();
    if (comm.rank() == 0) {
      auto link = comm.master_link();
      MasterOptions o;
      o.progress = false, o.mpi_ranks = comm.size(), o.epoch = epoch;
      SteadyClock clock;
      const RunReport r = run_master(job, part, *link, clock, o);
      double ready = 0;
      for (auto& w : r.workers) ready = std::max(ready, w.ready_seconds);
      const double s = r.wall_seconds - ready;
      const double n = double(part.buckets.size());
      std::printf("%5d %8.0f %10.3f %12.0f %12.2f %10.1f\n", tile, n, s, n / s, 1e6 * s / n,
                  n * tile * tile * 16 / s / 1e6);
      std::fflush(stdout);
    } else {
      auto port = comm.worker_port();
      run_worker(engine, ej, Resources{}, *port, comm.rank(), epoch, Pacing{});
    }
  }
  if (comm.rank() == 0) std::filesystem::remove_all(dir);
  return 0;
}
