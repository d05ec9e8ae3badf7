#include "dispatcher/mpi/launch_check.h"

#include <fmt/format.h>
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace dispatcher {

namespace {

long env_number(const Getenv& env, const char* name) {
  const char* v = env(name);
  if (!v || !*v) return 0;
  char* end = nullptr;
  long n = std::strtol(v, &end, 10);
  return *end ? 0 : n;
}

// The tasks Slurm started for this step (srun), or for the job when there is no step.
long slurm_tasks(const Getenv& env) {
  long step = env_number(env, "SLURM_STEP_NUM_TASKS");
  return step ? step : env_number(env, "SLURM_NTASKS");
}

std::string advice(MpiFlavour flavour) {
  return flavour == MpiFlavour::open_mpi
             ? "start it with 'srun --mpi=pmix' (Open MPI), or with mpirun inside the allocation"
             : "start it with 'srun --mpi=pmi2' (MPICH), or with mpiexec inside the allocation";
}

MpiFlavour this_flavour() {
#ifdef OPEN_MPI
  return MpiFlavour::open_mpi;
#else
  return MpiFlavour::mpich;
#endif
}

[[noreturn]] void fail(const std::string& error, const Getenv& env, bool initialized) {
  // Every task fails; one message is enough.
  if (env_number(env, "SLURM_PROCID") == 0)
    std::fprintf(stderr, "dispatcher: error: %s\n", error.c_str());
  if (initialized) MPI_Finalize();
  std::exit(2);
}

}  // namespace

bool launched_by_mpi(const Getenv& env) {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE", "PMI_FD"})
    if (const char* v = env(name); v && *v) return true;
  return false;
}

std::string launch_error(int world_size, const Getenv& env, MpiFlavour flavour) {
  long tasks = slurm_tasks(env);
  // A launcher's world is what was asked for (mpirun -np 1 inside an allocation, say).
  if (world_size != 1 || tasks <= 1 || launched_by_mpi(env)) return "";
  return fmt::format("Slurm started {}", tasks) +
         " tasks but MPI sees a world of 1 process in each (srun without an MPI plugin, or the "
         "program run straight from a batch script), so every task would render the whole job "
         "alone: " +
         advice(flavour);
}

std::string launch_error_before_init(const Getenv& env, MpiFlavour flavour) {
  // A task of an srun step (a batch script has no SLURM_STEP_ID) that no launcher set up.
  const char* step = env("SLURM_STEP_ID");
  if (flavour != MpiFlavour::open_mpi || !step || !*step || launched_by_mpi(env)) return "";
  return launch_error(1, env, flavour);
}

int init_mpi(int* argc, char*** argv) {
  const Getenv env = [](const char* name) { return std::getenv(name); };
  if (std::string e = launch_error_before_init(env, this_flavour()); !e.empty())
    fail(e, env, false);
  // Started without a launcher: a singleton that needs no daemon (nor ssh) to start.
  if (!launched_by_mpi(env)) setenv("OMPI_MCA_ess_singleton_isolated", "1", 0);
  int provided = 0;  // the worker's heartbeat thread sends while the loop renders
  MPI_Init_thread(argc, argv, MPI_THREAD_MULTIPLE, &provided);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (std::string e = launch_error(size, env, this_flavour()); !e.empty()) fail(e, env, true);
  return rank;
}

}  // namespace dispatcher
