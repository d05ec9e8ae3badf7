// The render node's loop, the paper's Algorithm 2, written once: take orders (bucket, revoke,
// stop), render the next bucket, hint the engine about what is queued behind it, send the
// result or the failure. It knows no transport: MPI ranks and the in-process worker are thin
// ports around it.
#pragma once

#include "dispatcher/run/link.h"

#include <atomic>

namespace dispatcher {

// Prepares the engine and says how it went (never throws).
WorkerHello prepare_engine(Engine& engine, const EngineJob& job, const Resources& resources);

// Emulated node speed (a benchmarking aid): a bucket of CPU cost c takes factor x c / speed,
// the difference waited out after the engine is done. factor 0: off.
struct Pacing {
  double factor = 0, speed = 1;
};

// Renders one bucket into a Result or Failed message (never throws). `epoch`: the job's start.
// `cancelled` (optional): once true, an emulated speed's wait ends (the engine is told apart).
Message render_bucket(Engine& engine, const Bucket& bucket, int rank, double epoch,
                      const Pacing& pacing = {}, const std::atomic<bool>* cancelled = nullptr);

// Prepares the engine, says hello, renders what the master orders until it says stop, says bye.
// Returns the stop order's peers_lost: a rank died, so the job ends without finalizing MPI.
bool run_worker(Engine& engine, const EngineJob& job, const Resources& resources, WorkerPort& port,
                int rank, double epoch, const Pacing& pacing = {});

// CPU seconds of this process plus its finished (reaped) children.
double cpu_seconds_with_children();
// This host's load average over the last minute (0 when unknown).
double load_average();
// This machine's host name.
std::string host_name();

}  // namespace dispatcher
