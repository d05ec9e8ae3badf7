// Hosts on this machine for multi-host tests, made and removed by scripts/cluster.
#pragma once

#include "harness.h"

#include <signal.h>

#include <chrono>
#include <functional>

namespace e2e {

inline const fs::path kClusterScript = kSource / "scripts/cluster";

inline std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

struct Hosts {
  fs::path state;
  std::string net, agent;  // NET/24 and the plm_rsh_agent string
  fs::path hostfile;
  std::vector<std::string> addresses;
  std::string up_log;  // scripts/cluster's start-up per host
  double up_seconds = 0;

  // The same state dir for the same test of the same build: a run that died before its
  // TearDown is cleaned up by the next `up` (which first tears down a stale state dir).
  // `ssh`: false for hosts that need only an address and a name (no sshd). `hide`: a folder
  // that every host but the first sees empty (no shared file system there).
  ::testing::AssertionResult up(int n, const std::string& name, const fs::path& cwd,
                                bool ssh = true, const fs::path& hide = {}) {
    state = fs::temp_directory_path() /
            ("dispatcher-cluster-" +
             std::to_string(std::hash<std::string>{}(kBinary.string()) % 100000) + "-" + name);
    auto t0 = std::chrono::steady_clock::now();
    std::vector<std::string> argv{kClusterScript.string(), "up", std::to_string(n), state.string()};
    if (!ssh) argv.push_back("--no-ssh");
    if (!hide.empty()) argv = argv + std::vector<std::string>{"--hide", hide.string()};
    Result r = run(argv, cwd);
    up_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    up_log = r.err;
    if (r.code != 0) return ::testing::AssertionFailure() << "cluster up: " << r.out << r.err;
    net = trimmed(slurp(state / "net"));
    agent = trimmed(slurp(state / "agent"));
    hostfile = state / "hostfile";
    std::stringstream lines(slurp(hostfile));
    for (std::string l; std::getline(lines, l);) addresses.push_back(l.substr(0, l.find(' ')));
    if (net.empty() || int(addresses.size()) != n)
      return ::testing::AssertionFailure() << "cluster up left no hostfile or net";
    return ::testing::AssertionSuccess();
  }

  ::testing::AssertionResult down(const fs::path& cwd) {
    if (state.empty()) return ::testing::AssertionSuccess();
    Result r = run({kClusterScript.string(), "down", state.string()}, cwd);
    if (r.code != 0 || fs::exists(state))
      return ::testing::AssertionFailure() << "cluster down: " << r.err;
    return ::testing::AssertionSuccess();
  }

  // Cuts host `i` (1-based) off mid-job, as a host failure does: its link is taken down and
  // every process in it is killed but the host's own sshd (which `down` stops). Returns how
  // many were killed.
  int cut(int i, const fs::path& cwd) {
    std::string ns;
    std::stringstream names(slurp(state / "netns"));
    for (std::string l; std::getline(names, l);)
      if (l.size() > 3 && l.substr(l.size() - 3) == "-h" + std::to_string(i)) ns = l;
    if (ns.empty()) return -1;
    run({"ip", "-n", ns, "link", "set", "eth0", "down"}, cwd);
    const std::string host_pid = trimmed(slurp(state / ("host." + std::to_string(i) + ".pid")));
    std::stringstream pids(run({"ip", "netns", "pids", ns}, cwd).out);
    int killed = 0;
    for (std::string pid; pids >> pid;)
      if (pid != host_pid && ::kill(std::stoi(pid), SIGKILL) == 0) ++killed;
    return killed;
  }

  // mpirun on the first host over `only` (--host) or the hostfile, over the hosts' network;
  // bounded, so a hung launch fails the test instead of the suite.
  std::vector<std::string> mpirun(int np, const std::string& only = "") const {
    std::vector<std::string> argv =
        on_first() + std::vector<std::string>{"timeout", "-k",
                                              "5",       "240",
                                              "mpirun",  "--allow-run-as-root",
                                              "-np",     std::to_string(np)};
    if (only.empty())
      argv = argv + std::vector<std::string>{"--hostfile", hostfile.string()};
    else
      argv = argv + std::vector<std::string>{"--host", only};
    // A sanitizer run's settings travel to the ranks on the other hosts too.
    for (const char* name : {"ASAN_OPTIONS", "UBSAN_OPTIONS", "LSAN_OPTIONS",
                             "OMPI_MCA_mca_base_component_disable_dlclose"})
      if (std::getenv(name)) argv = argv + std::vector<std::string>{"-x", name};
    return argv + std::vector<std::string>{"--mca",
                                           "plm_rsh_agent",
                                           agent,
                                           "--mca",
                                           "btl",
                                           "tcp,self",
                                           "--mca",
                                           "btl_tcp_if_include",
                                           net,
                                           "--mca",
                                           "oob_tcp_if_include",
                                           net};
  }

  // The prefix that runs a command on the first host (its network, its host name node1).
  std::vector<std::string> on_first() const {
    return {kClusterScript.string(), "exec", state.string()};
  }
};

}  // namespace e2e
