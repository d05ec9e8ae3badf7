// The worker's side: prepare the engine once, then render what the master sends.
#pragma once

#include "dispatcher/run/link.h"

#include <mpi.h>

namespace dispatcher {

// Prepares the engine and says how it went (never throws).
WorkerHello prepare_engine(Engine& engine, const EngineJob& job);

// Renders one bucket into a Result or Failed message (never throws). `epoch`: the job's start.
Message render_bucket(Engine& engine, const Bucket& bucket, int rank, double epoch);

double process_cpu_seconds();

// The worker loop of a rank under mpirun (rank 0 is the master).
void run_mpi_worker(Engine& engine, const EngineJob& job, MPI_Comm comm, double epoch);

}  // namespace dispatcher
