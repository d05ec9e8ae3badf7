// Hosts on this machine for multi-host tests, made and removed by scripts/cluster.
#pragma once

#include "harness.h"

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
  // `ssh`: false for hosts that need only an address and a name (no sshd).
  ::testing::AssertionResult up(int n, const std::string& name, const fs::path& cwd,
                                bool ssh = true) {
    state = fs::temp_directory_path() /
            ("dispatcher-cluster-" +
             std::to_string(std::hash<std::string>{}(kBinary.string()) % 100000) + "-" + name);
    auto t0 = std::chrono::steady_clock::now();
    std::vector<std::string> argv{kClusterScript.string(), "up", std::to_string(n), state.string()};
    if (!ssh) argv.push_back("--no-ssh");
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

  // The prefix that runs a command on the first host (its network, its host name node1).
  std::vector<std::string> on_first() const {
    return {kClusterScript.string(), "exec", state.string()};
  }
};

}  // namespace e2e
