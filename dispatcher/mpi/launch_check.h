// How the program was started, checked around MPI_Init. Open MPI and MPICH tell their ranks
// different things: Open MPI's mpirun sets OMPI_COMM_WORLD_SIZE, PMIx launchers (Open MPI,
// srun --mpi=pmix) PMIX_RANK, MPICH's Hydra and srun --mpi=pmi2 PMI_RANK/PMI_SIZE/PMI_FD.
// With none of them a process is a singleton: a world of 1.
#pragma once

#include <functional>
#include <string>

namespace dispatcher {

using Getenv = std::function<const char*(const char*)>;

enum class MpiFlavour { open_mpi, mpich };

// True when some MPI launcher started this process (it is not a singleton).
bool launched_by_mpi(const Getenv& env);

// Why this start is wrong, or "" when it is fine. Slurm started several tasks
// (SLURM_STEP_NUM_TASKS, or SLURM_NTASKS in a batch script) but MPI sees a world of 1 that no
// launcher made: srun without an MPI plugin, or the program run straight from a batch
// script. Every task would render the whole job alone.
std::string launch_error(int world_size, const Getenv& env, MpiFlavour flavour);

// Open MPI under a plain srun aborts inside MPI_Init with advice about rebuilding Slurm;
// this says the same as launch_error before MPI_Init gets there ("" otherwise).
std::string launch_error_before_init(const Getenv& env, MpiFlavour flavour);

// MPI_Init for main: a singleton needs no daemon (Open MPI's ess_singleton_isolated, which
// MPICH ignores); a wrong launch ends every task with exit code 2 and a message from the
// first. Returns this process's rank.
int init_mpi(int* argc, char*** argv);

}  // namespace dispatcher
