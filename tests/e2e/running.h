// A child process the test does not wait for at once (to kill one of its ranks, or cut its
// host, while it runs).
#pragma once

#include "harness.h"

namespace e2e {

// A child started without waiting, so the test can kill one of its ranks.
struct Running {
  pid_t pid = -1;
  int wait() {
    int status = 0;
    waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
};

// Starts argv in cwd (no shell), stdout and stderr to `log`; pid -1 if it could not start.
inline Running start(const std::vector<std::string>& argv, const fs::path& cwd,
                     const fs::path& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  fs::path old = fs::current_path();
  fs::current_path(cwd);
  Running r;
  if (posix_spawnp(&r.pid, args[0], &fa, nullptr, args.data(), environ) != 0) r.pid = -1;
  fs::current_path(old);
  posix_spawn_file_actions_destroy(&fa);
  return r;
}

}  // namespace e2e
