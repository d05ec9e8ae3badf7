// A long-running process a test starts (argument vector, no shell) and stops by its own PID,
// also when the test fails: the destructor stops it.
#pragma once

#include "harness.h"
#include "running.h"

#include <signal.h>

#include <chrono>
#include <thread>

namespace e2e {

class Daemon {
public:
  Daemon() = default;
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;
  ~Daemon() { stop(); }

  // Starts argv in cwd, stdout and stderr to `log`. False if it could not be started.
  bool start(const std::vector<std::string>& argv, const fs::path& cwd, const fs::path& log) {
    log_ = log;
    pid_ = e2e::start(argv, cwd, log).pid;
    return pid_ > 0;
  }

  pid_t pid() const { return pid_; }
  std::string log() const { return slurp(log_); }

  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return false;
    }
    return true;
  }

  // Waits up to `limit` for it to end by itself; its exit code, or -1 (still running).
  int wait(std::chrono::milliseconds limit) {
    auto until = std::chrono::steady_clock::now() + limit;
    while (running() && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return running() ? -1 : code_;
  }

  // SIGTERM, then SIGKILL after `grace`; reaps it.
  void stop(std::chrono::milliseconds grace = std::chrono::seconds(10)) {
    if (!running()) return;
    kill(pid_, SIGTERM);
    auto until = std::chrono::steady_clock::now() + grace;
    while (running() && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (running()) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }

private:
  pid_t pid_ = -1;
  int code_ = -1;
  fs::path log_;
};

}  // namespace e2e
