// The master: hands buckets out as workers ask, merges what comes back, writes the frames and
// the report. Algorithm 1 of the paper, with prefetch and tail stealing from Schedule.
#pragma once

#include "dispatcher/run/link.h"
#include "dispatcher/run/partition.h"
#include "dispatcher/run/report.h"

#include <functional>

namespace dispatcher {

class Film;

// What a caller may take from each finished frame's film before it is dropped.
struct FrameTap {
  std::vector<int> prefix_samples;  // the films keep the image at these sample counts
  std::function<void(int frame, const Film& film)> frame_done;
};

// Throws Error (after stopping every worker) when the job cannot finish.
RunReport run_master(const Job& job, const Partition& partition, Link& link, int mpi_ranks,
                     double epoch, const FrameTap* tap = nullptr);

}  // namespace dispatcher
