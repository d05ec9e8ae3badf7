// End-to-end under Slurm: a one-node Slurm of the test's own (munged, slurmctld -D, slurmd -D,
// a slurm.conf in the test's directory: the system's /etc/slurm and /etc/munge are not used).
// The daemons run on a host that scripts/cluster makes (a network namespace with its own
// address and host name, no sshd), so their ports meet nothing else on this machine, and the test
// stops them by their PIDs, also when it fails.
#include "cluster.h"
#include "daemon.h"
#include "harness.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <random>
#include <thread>

using namespace e2e;
using nlohmann::json;

namespace {

const fs::path kSbatch = kSource / "jobs/slurm/render.sbatch";
// srun's MPI plugin: Open MPI's ranks speak PMIx, MPICH's PMI-2.
#ifdef E2E_MPICH
const std::string kSrunMpi = "pmi2";
#else
const std::string kSrunMpi = "pmix";
#endif

using Env = std::vector<std::pair<std::string, std::string>>;

struct Slurm : DispatcherTest {
  Hosts hosts;
  fs::path conf;  // SLURM_CONF for the clients
  Daemon munged, slurmctld, slurmd;

  void SetUp() override {
    DispatcherTest::SetUp();
    ASSERT_TRUE(hosts.up(
        1, std::string("slurm-") + ::testing::UnitTest::GetInstance()->current_test_info()->name(),
        dir, /*ssh=*/false));
    auto t0 = std::chrono::steady_clock::now();
    fs::path s = dir / "s";  // short: Slurm's socket paths below it must fit in sun_path
    for (auto sub : {"ctld", "d", "pmix"}) fs::create_directories(s / sub);
    // munged wants a key only its user reads, and a socket directory everyone can enter.
    {
      std::random_device rd;
      std::string key(1024, '\0');
      for (auto& c : key) c = char(rd());
      std::ofstream(s / "munge.key", std::ios::binary) << key;
      chmod((s / "munge.key").c_str(), 0600);
    }
    ASSERT_TRUE(munged.start(
        {"munged", "-F", "--socket=" + (s / "munge.sock").string(),
         "--key-file=" + (s / "munge.key").string(), "--log-file=" + (s / "munged.log").string(),
         "--pid-file=" + (s / "munged.pid").string(),
         "--seed-file=" + (s / "munged.seed").string()},
        dir, s / "munged.out"));
    conf = s / "slurm.conf";
    const std::string addr = hosts.addresses[0];
    const unsigned cpus = std::max(1u, std::thread::hardware_concurrency());
    std::ofstream(conf)
        << "ClusterName=dispatcher-test\n"
        << "SlurmctldHost=node1(" << addr << ")\n"
        << "AuthType=auth/munge\nCredType=cred/munge\n"
        << "AuthInfo=socket=" << (s / "munge.sock").string() << "\n"
        << "MpiDefault=none\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
        << "SlurmUser=root\nSlurmdUser=root\n"
        << "StateSaveLocation=" << (s / "ctld").string() << "\n"
        << "SlurmdSpoolDir=" << (s / "d").string() << "\n"
        << "SlurmctldPidFile=" << (s / "slurmctld.pid").string() << "\n"
        << "SlurmdPidFile=" << (s / "slurmd.pid").string() << "\n"
        << "SlurmctldLogFile=" << (s / "slurmctld.log").string() << "\n"
        << "SlurmdLogFile=" << (s / "slurmd.log").string() << "\n"
        << "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n"
        << "AccountingStorageType=accounting_storage/none\n"
        << "JobAcctGatherType=jobacct_gather/none\nJobCompType=jobcomp/none\n"
        << "ReturnToService=2\n"
        << "NodeName=node1 NodeAddr=" << addr << " CPUs=" << cpus
        << " RealMemory=1000 State=UNKNOWN\n"
        << "PartitionName=debug Nodes=node1 Default=YES MaxTime=INFINITE "
           "State=UP OverSubscribe=FORCE:4\n";
    // PMIx's per-step directories, named by job id, are in /tmp by default: another test's
    // Slurm (with the same job ids) would collide there.
    std::ofstream(s / "mpi.conf") << "PMIxCliTmpDirBase=" << (s / "pmix").string() << "\n";
    // On node1: `cluster exec` enters its namespaces and execs, so these PIDs are the daemons'.
    ASSERT_TRUE(slurmctld.start(
        hosts.on_first() + std::vector<std::string>{"slurmctld", "-D", "-f", conf.string()}, dir,
        s / "slurmctld.out"));
    ASSERT_TRUE(slurmd.start(
        hosts.on_first() + std::vector<std::string>{"slurmd", "-D", "-f", conf.string()}, dir,
        s / "slurmd.out"));
    // Up when the node is idle (bounded: a broken set-up fails here with the daemons' logs).
    bool idle = false;
    for (int i = 0; i < 300 && !idle; ++i) {
      ASSERT_TRUE(munged.running() && slurmctld.running() && slurmd.running())
          << munged.log() << slurmctld.log() << slurmd.log();
      idle = trimmed(client({"sinfo", "-h", "-o", "%t"}).out) == "idle";
      if (!idle) std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    ASSERT_TRUE(idle) << slurmctld.log() << slurmd.log();
    std::printf(
        "one-node Slurm up (munged, slurmctld, slurmd, node idle): %.2f s, after %.2f s "
        "for its host\n",
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
        hosts.up_seconds);
  }

  void TearDown() override {
    // Jobs a failed test left are Slurm's to end (their slurmstepd are not slurmd's children).
    if (slurmctld.running()) {
      client({"scancel", "--partition=debug"});
      for (int i = 0; i < 50 && !trimmed(client({"squeue", "-h"}).out).empty(); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    slurmd.stop();
    slurmctld.stop();
    munged.stop();
    EXPECT_TRUE(hosts.down(dir));
    DispatcherTest::TearDown();
  }

  // A Slurm client command on node1, bounded.
  Result client(const std::vector<std::string>& argv, Env env = {}) {
    env.push_back({"SLURM_CONF", conf.string()});
    return run(hosts.on_first() + std::vector<std::string>{"timeout", "-k", "5", "150"} + argv, dir,
               env);
  }

  std::vector<std::string> job(const std::string& out) {
    return {(kSource / "jobs/scenes/demo.pov").string(),
            "-o",
            out,
            "--width",
            "64",
            "--height",
            "48",
            "--spp",
            "4",
            "--bucket-size",
            "16"};
  }

  void expect_like_one_process(const std::string& out) {
    Result one = render(0, job("one.exr") + std::vector<std::string>{"--threads", "1"});
    ASSERT_EQ(one.code, 0) << one.err;
    Image a = read_image(dir / "one.exr"), b = read_image(dir / out);
    ASSERT_TRUE(a.ok() && b.ok()) << out;
    EXPECT_TRUE(a.pixels == b.pixels) << out << " differs from one process's image";
  }
};

}  // namespace

TEST_F(Slurm, SrunWithPmiMakesOneWorldOfAllTasks) {
  Result r = client(std::vector<std::string>{"srun", "--mpi=" + kSrunMpi, "-n", "3", "-O",
                                             kBinary.string(), "render"} +
                    job("srun.exr"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  json rep = json::parse(slurp(dir / "srun.exr.report.json"));
  EXPECT_EQ(rep["ranks"], 3) << "the world size is srun's task count";
  EXPECT_EQ(rep["workers"].size(), 2u);
  expect_like_one_process("srun.exr");
}

TEST_F(Slurm, SbatchOfTheExampleRenders) {
  Result r =
      client(std::vector<std::string>{"sbatch", "--wait", "--output=" + (dir / "job.out").string(),
                                      kSbatch.string()} +
                 job("sbatch.exr"),
             {{"DISPATCHER", kBinary.string()}, {"SRUN_MPI", kSrunMpi}});
  std::string out = slurp(dir / "job.out");
  ASSERT_EQ(r.code, 0) << r.out << r.err << out;
  // The script prints SLURM_NTASKS; the report says how many ranks MPI saw.
  auto at = out.find("tasks: ");
  ASSERT_NE(at, std::string::npos) << out;
  int tasks = std::stoi(out.substr(at + 7));
  EXPECT_EQ(tasks, 3) << "the example's #SBATCH --ntasks";
  json rep = json::parse(slurp(dir / "sbatch.exr.report.json"));
  EXPECT_EQ(rep["ranks"], tasks) << out;
  expect_like_one_process("sbatch.exr");
}

// A plain srun (no PMI plugin) would make every task a world of its own: Open MPI's abort in
// MPI_Init, MPICH's singletons.
TEST_F(Slurm, PlainSrunIsRefusedWithAdvice) {
  Result r = client(std::vector<std::string>{"srun", "-n", "2", "-O", kBinary.string(), "render"} +
                    job("plain.exr"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("Slurm started 2 tasks"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("srun --mpi=" + kSrunMpi), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "plain.exr"));
}
