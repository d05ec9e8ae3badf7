// The master: hands buckets out as workers ask, merges what comes back, writes the frames and
// the report. Algorithm 1 of the paper, with prefetch and tail stealing from Schedule.
#pragma once

#include "dispatcher/link.h"
#include "dispatcher/partition.h"
#include "dispatcher/report.h"

namespace dispatcher {

// Throws Error (after stopping every worker) when the job cannot finish.
RunReport run_master(const Job& job, const Partition& partition, Link& link, int mpi_ranks,
                     double epoch);

}  // namespace dispatcher
