// Rank 0's side of the program. The collective steps of a render (render_run.cpp) run on every
// rank; rank 0 then runs the master, which writes the frames (an RGB PNG with libpng, any other
// image through the OpenImageIO module, film.h) and the report. What needs OpenImageIO
// throughout, the live page, colour management, compare and simulate, is OiioSide, in the
// module (dispatcher/core/oiio_module.h): rank 0 loads it only for a job or command that uses
// it, a worker rank never.
#pragma once

#include "dispatcher/run/journal.h"
#include "dispatcher/run/render_run.h"
#include "dispatcher/run/worker.h"

#include <memory>
#include <string>
#include <vector>

namespace dispatcher {

class LiveView;
struct CompareOptions;
struct SimulateOptions;
struct AdviseOptions;

// What every rank knows once the collective steps of a render have run.
struct RenderSetup {
  Job job;
  std::unique_ptr<Engine> engine;
  EngineJob engine_job;
  Partition partition;
  std::unique_ptr<Journal> journal;  // rank 0
  std::shared_ptr<LiveView> live;    // rank 0, with --serve: what the page shows (and its server)
  std::vector<Message> resumed;      // rank 0: from the journal of an earlier run
  std::vector<int> frames_done;      // rank 0: frames that run wrote
  Pacing pacing;                     // emulated node speed of this rank
  int channels = 3;                  // of the frames (the engine's capabilities)
};

// The master over the workers' link (or a worker thread of its own when alone); writes the
// frames and, when asked, the report. Never throws: the outcome says what failed.
RenderOutcome master_on_rank0(const RenderRequest& request, const Communicator& comm,
                              RenderSetup& s, const Resources& resources, double epoch,
                              double resource_cpu);

// Whether rank 0 needs the OpenImageIO module for this job (its frames' format and channels,
// the live page, colour management).
bool job_needs_oiio(const Job& job, int channels);

class OiioSide {
public:
  virtual ~OiioSide() = default;
  // The live page for --serve, its server started. Throws Error.
  virtual std::shared_ptr<LiveView> serve(const Job& job, const Partition& partition,
                                          int ranks) const = 0;
  // Throws Error when the scene's colour management cannot be applied (display.h).
  virtual void check_display(const DisplayTransform& t) const = 0;
  // `dispatcher compare` (every rank), `dispatcher simulate` and its --advise (rank 0).
  virtual int compare(const CompareOptions& options, const Communicator& comm) const = 0;
  virtual int simulate(const SimulateOptions& options) const = 0;
  virtual int advise(const AdviseOptions& options) const = 0;
};

// The module's side, loaded on first use. Throws Error when the module cannot be loaded.
const OiioSide& oiio_side();

}  // namespace dispatcher
