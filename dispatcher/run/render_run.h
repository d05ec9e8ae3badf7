// One distributed render of a job over the ranks of a communicator: what `dispatcher render`
// does, and what `dispatcher compare` does once per run. Every rank calls it with the same
// request; rank 0 is the master, the others render (one process renders alone).
#pragma once

#include "dispatcher/mpi/communicator.h"
#include "dispatcher/run/job.h"
#include "dispatcher/run/report.h"

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace dispatcher {

struct RenderRequest {
  std::filesystem::path input;    // scene or job file
  std::vector<Setting> settings;  // command-line settings, which win over the job file
  // Non-empty: sample-range buckets ending at each of these counts (ascending, the last one the
  // job's spp), and the image of every such prefix kept (compare's sample sweeps).
  std::vector<int> prefix_samples;
  bool verbose = true;  // print the image, report and timing lines (render)
};

struct RenderOutcome {
  int code = 0;  // 0 rendered, 2 the job or scene is bad, 1 failed on the way
  // A rank died: the job ended without the closing collectives, and the process must exit
  // without finalizing MPI (which would wait for the dead rank forever).
  bool abandon_mpi = false;
  std::string error;                // what went wrong, for every rank
  std::optional<RunReport> report;  // rank 0, once rendered
  // Rank 0, with prefix_samples: linear pixels of the first frame at each sample count.
  std::map<int, std::vector<float>> prefixes;
  int channels = 3;
  Encoding encoding = Encoding::Linear;
  // Rank 0: CPU seconds of every rank and the engine processes it started, summed over ranks.
  double cpu_seconds = 0;
};

// Never throws for a bad job or engine failure: the outcome says so, the same on every rank.
RenderOutcome render_job(const RenderRequest& request, const Communicator& comm);

// Every rank: the first error any rank met, the same on every rank: rank 0's own, else
// "rank R on host H: error" of the lowest rank that met one; empty when none did.
std::string rank_error(const Communicator& comm, const std::string& error);

// The engine's view of a job (threads already resolved).
EngineJob engine_job(const Job& job, int threads);

}  // namespace dispatcher
