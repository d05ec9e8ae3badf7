#include "adapters/process/process.h"

#include "adapters/engine.h"
#include "dispatcher/core/memory.h"

#include <fmt/format.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <deque>
#include <fstream>
#include <thread>

extern char** environ;

namespace dispatcher {
namespace fs = std::filesystem;

fs::path find_on_path(const std::string& program) {
  if (program.find('/') != std::string::npos)
    return access(program.c_str(), X_OK) == 0 ? fs::path(program) : fs::path();
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= dirs.size()) {
    size_t end = dirs.find(':', start);
    if (end == std::string::npos) end = dirs.size();
    fs::path candidate = fs::path(dirs.substr(start, end - start)) / program;
    if (access(candidate.c_str(), X_OK) == 0 && !fs::is_directory(candidate)) return candidate;
    start = end + 1;
  }
  return {};
}

std::string tail_of_file(const fs::path& file, int lines) {
  std::ifstream in(file);
  std::deque<std::string> last;
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    last.push_back(line);
    if (int(last.size()) > lines) last.pop_front();
  }
  std::string out;
  for (auto& l : last) out += (out.empty() ? "" : "\n") + l;
  return out;
}

Process::Process(const ProcessSpec& spec) {
  if (spec.argv.empty()) throw Error("internal: empty command");
  fs::path program = find_on_path(spec.argv[0]);
  if (program.empty()) throw Error("'" + spec.argv[0] + "' was not found on PATH");

  // Environment: ours (or only PATH), with the spec's changes.
  std::map<std::string, std::string> env;
  for (char** e = environ; *e; ++e) {
    std::string kv = *e;
    auto eq = kv.find('=');
    if (eq == std::string::npos) continue;
    std::string k = kv.substr(0, eq);
    if (!spec.clear_env || k == "PATH") env[k] = kv.substr(eq + 1);
  }
  for (auto& [k, v] : spec.env) {
    if (v.empty())
      env.erase(k);
    else
      env[k] = v;
  }
  std::vector<std::string> env_strings;
  for (auto& [k, v] : env) env_strings.push_back(k + "=" + v);
  std::vector<char*> envp, argv;
  for (auto& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::vector<std::string> args = spec.argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  auto out = spec.stdout_file.empty() ? fs::path("/dev/null") : spec.stdout_file;
  auto err = spec.stderr_file.empty() ? fs::path("/dev/null") : spec.stderr_file;
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  for (auto [parent, child] : spec.fds) posix_spawn_file_actions_adddup2(&fa, parent, child);
  if (!spec.cwd.empty()) posix_spawn_file_actions_addchdir_np(&fa, spec.cwd.c_str());

  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setpgroup(&attr, 0);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK);

  int rc = posix_spawn(&pid_, program.c_str(), &fa, &attr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    pid_ = -1;
    throw Error("cannot start '" + spec.argv[0] + "': " + std::strerror(rc));
  }
  watch_ = std::make_unique<MemoryWatch>(pid_, spec.memory_limit);
}

Process::Process(Process&& o) noexcept
    : pid_(o.pid_), status_(o.status_), watch_(std::move(o.watch_)) {
  o.pid_ = -1;
}

Process& Process::operator=(Process&& o) noexcept {
  if (this != &o) {
    kill();
    pid_ = o.pid_, status_ = o.status_, watch_ = std::move(o.watch_);
    o.pid_ = -1;
  }
  return *this;
}

std::string Process::out_of_memory_message() const {
  if (!watch_) return dispatcher::out_of_memory(0);
  return fmt::format("{}: {} resident when it was killed",
                     dispatcher::out_of_memory(watch_->limit()),
                     format_bytes(watch_->resident_when_killed()));
}

void Process::ended(int st) { status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st); }

Process::~Process() { kill(); }

bool Process::running() {
  if (pid_ < 0 || status_) return false;
  int st = 0;
  pid_t r = watch_->reap(&st, WNOHANG);
  if (r == pid_) {
    ended(st);
    return false;
  }
  return r == 0;
}

std::optional<int> Process::wait(double timeout) {
  if (pid_ < 0) return status_;
  using clock = std::chrono::steady_clock;
  auto deadline = clock::now() + std::chrono::duration<double>(timeout);
  auto nap = std::chrono::microseconds(200);
  while (running()) {
    if (timeout > 0 && clock::now() >= deadline) {
      kill();
      return std::nullopt;
    }
    std::this_thread::sleep_for(nap);
    nap = std::min(nap * 2, std::chrono::microseconds(5000));
  }
  return status_;
}

void Process::kill() {
  if (pid_ < 0) return;
  if (!status_) {
    ::kill(-pid_, SIGKILL);  // the whole group
    int st = 0;
    while (watch_->reap(&st, 0) < 0 && errno == EINTR) {
    }
    ended(st);
  }
  pid_ = -1;
}

}  // namespace dispatcher
