// The master, the paper's Algorithm 1: give each rank work; while buckets are unfinished, wait
// for a finished bucket, add it to the image, give that rank the next bucket; then "stop".
// Prefetch, retries and tail stealing come from Schedule. It runs over any Link and any Clock:
// MPI ranks in real time, a worker thread, or the simulator's virtual ranks and time.
#pragma once

#include "dispatcher/core/clock.h"
#include "dispatcher/run/frame_assembler.h"
#include "dispatcher/run/link.h"
#include "dispatcher/run/partition.h"
#include "dispatcher/run/report.h"

namespace dispatcher {

class Journal;
class LiveView;

struct MasterOptions {
  int mpi_ranks = 1;             // for the report
  bool progress = true;          // the progress line on stderr
  bool write_frames = true;      // false: the simulator, which has no pixels
  double epoch = -1;             // the job's start on `clock` (< 0: when the master starts)
  Journal* journal = nullptr;    // every accepted bucket goes here before it counts
  std::vector<Message> resumed;  // results from an earlier run's journal
  std::vector<int> frames_done;  // frames an earlier run wrote: nothing to render
  bool* peers_lost = nullptr;    // set when a rank is lost (also when the job then fails)
  LiveView* live = nullptr;      // --serve: snapshots for the live page, a few a second
};

// Throws Error (after stopping every worker) when the job cannot finish.
RunReport run_master(const Job& job, const Partition& partition, Link& link, const Clock& clock,
                     const MasterOptions& options, const FrameTap* tap = nullptr);

}  // namespace dispatcher
