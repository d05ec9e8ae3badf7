#include "dispatcher/mpi/launch_check.h"

#include <gtest/gtest.h>

#include <map>

using namespace dispatcher;

namespace {

struct Env {
  std::map<std::string, std::string> vars;
  Getenv get() const {
    return [this](const char* name) -> const char* {
      auto it = vars.find(name);
      return it == vars.end() ? nullptr : it->second.c_str();
    };
  }
};

// What a task of `srun -n 3` sees with no MPI plugin.
Env plain_srun() {
  return {{{"SLURM_NTASKS", "3"},
           {"SLURM_STEP_NUM_TASKS", "3"},
           {"SLURM_STEP_ID", "0"},
           {"SLURM_PROCID", "1"}}};
}

}  // namespace

TEST(LaunchCheck, SeveralSlurmTasksEachAWorldOfOneIsAnError) {
  Env env = plain_srun();
  std::string e = launch_error(1, env.get(), MpiFlavour::open_mpi);
  EXPECT_NE(e.find("Slurm started 3 tasks"), std::string::npos) << e;
  EXPECT_NE(e.find("srun --mpi=pmix"), std::string::npos) << e;
  std::string m = launch_error(1, env.get(), MpiFlavour::mpich);
  EXPECT_NE(m.find("srun --mpi=pmi2"), std::string::npos) << m;
}

TEST(LaunchCheck, AWorldAsLargeAsTheTasksIsFine) {
  Env env = plain_srun();
  env.vars["PMIX_RANK"] = "1";
  EXPECT_EQ(launch_error(3, env.get(), MpiFlavour::open_mpi), "");
}

TEST(LaunchCheck, OneTaskOrNoSlurmIsFine) {
  EXPECT_EQ(launch_error(1, Env{}.get(), MpiFlavour::open_mpi), "");
  EXPECT_EQ(launch_error(1, Env{{{"SLURM_NTASKS", "1"}}}.get(), MpiFlavour::open_mpi), "");
  EXPECT_EQ(launch_error(1, Env{{{"SLURM_NTASKS", "junk"}}}.get(), MpiFlavour::open_mpi), "");
}

// A batch script of `#SBATCH -n 3` that runs the program itself, without srun.
TEST(LaunchCheck, TheBatchScriptAloneIsAnError) {
  Env env{{{"SLURM_NTASKS", "3"}, {"SLURM_JOB_ID", "7"}}};
  EXPECT_NE(launch_error(1, env.get(), MpiFlavour::open_mpi), "");
  // ... but mpirun inside the allocation tells every rank the world it made.
  EXPECT_EQ(launch_error(4, env.get(), MpiFlavour::open_mpi), "");
}

TEST(LaunchCheck, TheStepsOwnTaskCountWins) {
  Env env{{{"SLURM_NTASKS", "3"}, {"SLURM_STEP_NUM_TASKS", "1"}, {"SLURM_STEP_ID", "0"}}};
  EXPECT_EQ(launch_error(1, env.get(), MpiFlavour::open_mpi), "");
}

TEST(LaunchCheck, OpenMpiUnderPlainSrunIsCaughtBeforeMpiInit) {
  Env env = plain_srun();
  EXPECT_NE(launch_error_before_init(env.get(), MpiFlavour::open_mpi), "");
  // MPICH makes singletons there; the check after MPI_Init sees them.
  EXPECT_EQ(launch_error_before_init(env.get(), MpiFlavour::mpich), "");
  for (const char* var : {"PMIX_RANK", "PMI_RANK", "PMI_FD", "OMPI_COMM_WORLD_SIZE"}) {
    Env launched = plain_srun();
    launched.vars[var] = "1";
    EXPECT_EQ(launch_error_before_init(launched.get(), MpiFlavour::open_mpi), "") << var;
    EXPECT_TRUE(launched_by_mpi(launched.get())) << var;
  }
  EXPECT_FALSE(launched_by_mpi(plain_srun().get()));
}

// mpirun -np 1 inside an allocation: the launcher's world of 1 is what was asked for.
TEST(LaunchCheck, ALaunchersWorldOfOneIsFine) {
  Env env{{{"SLURM_NTASKS", "3"},
           {"SLURM_STEP_NUM_TASKS", "2"},
           {"SLURM_STEP_ID", "0"},
           {"OMPI_COMM_WORLD_SIZE", "1"}}};
  EXPECT_EQ(launch_error(1, env.get(), MpiFlavour::open_mpi), "");
  EXPECT_EQ(launch_error_before_init(env.get(), MpiFlavour::open_mpi), "");
}
