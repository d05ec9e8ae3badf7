// `dispatcher compare`: one scene, several engines and settings, each run an ordinary
// distributed render over the same ranks (every rank walks the same plan; rank 0 is the master
// of each run), then error against references, the report and the trade summarised.
#pragma once

#include "dispatcher/compare/compare_plan.h"
#include "dispatcher/compare/compare_report.h"
#include "dispatcher/mpi/communicator.h"

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace dispatcher {

// Runs the comparison on every rank of `comm`; rank 0 writes the report. Returns the exit code.
// Throws Error (on every rank alike) for bad options.
int run_compare(const CompareOptions& options, const Communicator& comm);

}  // namespace dispatcher
