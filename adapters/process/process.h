// Engine subprocesses, started with an argument vector (posix_spawn), never through a shell:
// scenes are untrusted input. Each child leads its own process group, so a timeout kills the
// engine and everything it started.
#pragma once

#include "adapters/process/memory.h"

#include <sys/types.h>

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace dispatcher {

struct ProcessSpec {
  std::vector<std::string> argv;           // argv[0] is looked up on PATH
  std::filesystem::path cwd;               // empty: inherit
  std::map<std::string, std::string> env;  // set (or, with an empty value, unset) in the child
  bool clear_env = false;                  // start from PATH only, plus `env`
  std::filesystem::path stdout_file;       // empty: /dev/null
  std::filesystem::path stderr_file;       // empty: /dev/null
  std::vector<std::pair<int, int>> fds;    // (parent fd, child fd) to pass through
  // Bytes the child and what it starts may hold resident together; over it, the group is
  // killed and out_of_memory() says so (memory.h). 0: no limit.
  std::uint64_t memory_limit = 0;
};

class Process {
public:
  Process() = default;
  explicit Process(const ProcessSpec& spec);  // throws Error when it cannot start
  Process(Process&& other) noexcept;
  Process& operator=(Process&& other) noexcept;
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process();  // kills the group if still running

  bool running();
  // Waits for the exit; with timeout > 0 kills the group after that many seconds and returns
  // nothing. The exit status: 0..255 for an exit, 128 + N for signal N.
  std::optional<int> wait(double timeout_seconds = 0);
  void kill();
  // SIGKILL to the group from another thread while wait() runs in this one (which then sees
  // the signal as the exit status).
  void interrupt() {
    if (watch_) watch_->kill_group();
  }
  pid_t pid() const { return pid_; }
  // True when it was killed for holding more than spec.memory_limit, with the message every
  // engine gives then: "out of memory (limit 512 MiB): 530 MiB resident when it was killed".
  bool out_of_memory() const { return watch_ && watch_->exceeded(); }
  std::string out_of_memory_message() const;
  // The largest peak resident set of the child and the processes under it, sampled while it
  // ran (every 10 ms).
  std::uint64_t peak_resident_bytes() const { return watch_ ? watch_->peak_resident_bytes() : 0; }

private:
  // Records how the child ended (waitpid's status).
  void ended(int status);

  pid_t pid_ = -1;
  std::optional<int> status_;
  std::unique_ptr<MemoryWatch> watch_;  // while the child may run; kept to say why it died
};

// The full path of `program` on PATH, or empty.
std::filesystem::path find_on_path(const std::string& program);

// The last `lines` lines of a text file (for error messages quoting an engine's stderr).
std::string tail_of_file(const std::filesystem::path& file, int lines = 8);

}  // namespace dispatcher
