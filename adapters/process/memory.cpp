#include "adapters/process/memory.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

namespace dispatcher {
namespace fs = std::filesystem;
namespace {

// `pid` and the processes under it: every thread's children, and theirs
// (/proc/PID/task/TID/children).
std::vector<pid_t> tree_of(pid_t pid) {
  std::vector<pid_t> all{pid};
  for (size_t i = 0; i < all.size() && all.size() < 4096; ++i) {
    std::error_code ec;
    for (fs::directory_iterator it("/proc/" + std::to_string(all[i]) + "/task", ec), end;
         !ec && it != end; it.increment(ec)) {
      std::ifstream children(it->path() / "children");
      for (pid_t child; children >> child;) all.push_back(child);
    }
  }
  return all;
}

// A field of /proc/PID/status in kB ("VmHWM:"), as bytes; 0 when the process is gone.
std::uint64_t status_bytes(pid_t pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.compare(0, field.size(), field) == 0)
      return std::stoull(line.substr(field.size())) * 1024;
  return 0;
}

// Bytes resident now in one process (/proc/PID/statm); 0 when it is gone.
std::uint64_t resident_bytes(pid_t pid) {
  static const std::uint64_t page = std::uint64_t(sysconf(_SC_PAGESIZE));
  std::ifstream statm("/proc/" + std::to_string(pid) + "/statm");
  std::uint64_t size = 0, resident = 0;
  return statm >> size >> resident ? resident * page : 0;
}

// The children alive now, and the largest peak any child reached, for engine_peak_rss_bytes.
std::mutex live_mutex;
std::set<pid_t> live;
std::atomic<std::uint64_t> peak_seen{0};

void raise_to(std::atomic<std::uint64_t>& peak, std::uint64_t value) {
  for (std::uint64_t now = peak.load(); value > now && !peak.compare_exchange_weak(now, value);) {
  }
}

}  // namespace

std::uint64_t tree_resident_bytes(pid_t pid) {
  std::uint64_t sum = 0;
  for (pid_t p : tree_of(pid)) sum += resident_bytes(p);
  return sum;
}

std::uint64_t tree_peak_resident_bytes(pid_t pid) {
  std::uint64_t peak = 0;
  for (pid_t p : tree_of(pid)) peak = std::max(peak, status_bytes(p, "VmHWM:"));
  return peak;
}

std::uint64_t engine_peak_rss_bytes() {
  std::vector<pid_t> now;
  {
    std::lock_guard lock(live_mutex);
    now.assign(live.begin(), live.end());
  }
  for (pid_t p : now) raise_to(peak_seen, tree_peak_resident_bytes(p));
  return peak_seen.load();
}

MemoryWatch::MemoryWatch(pid_t pid, std::uint64_t limit) : pid_(pid), limit_(limit) {
  {
    std::lock_guard lock(live_mutex);
    live.insert(pid_);
  }
  thread_ = std::thread([this] { run(); });
}

MemoryWatch::~MemoryWatch() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(live_mutex);
  live.erase(pid_);
}

pid_t MemoryWatch::reap(int* status, int flags) {
  std::lock_guard lock(mutex_);
  if (reaped_) {
    errno = ECHILD;
    return -1;
  }
  const pid_t r = waitpid(pid_, status, flags);
  if (r == pid_) {
    reaped_ = true;
    std::lock_guard live_lock(live_mutex);
    live.erase(pid_);
  }
  return r;
}

// Every 10 ms: the tree's peak (VmHWM, which a child gains only after its exec, unlike
// getrusage's maximum, which a posix_spawn'ed child inherits from its parent) and, with a
// limit, what it holds now.
void MemoryWatch::kill_group() {
  std::lock_guard lock(mutex_);
  if (!reaped_) ::kill(-pid_, SIGKILL);
}

void MemoryWatch::run() {
  std::unique_lock lock(mutex_);
  while (!stop_ && !reaped_) {
    lock.unlock();
    std::uint64_t peak = 0, resident = 0;
    for (pid_t p : tree_of(pid_)) {
      peak = std::max(peak, status_bytes(p, "VmHWM:"));
      if (limit_ > 0) resident += resident_bytes(p);
    }
    raise_to(peak_, peak);
    raise_to(peak_seen, peak);
    lock.lock();
    if (resident > limit_ && !reaped_ && !stop_) {
      resident_ = resident;
      exceeded_ = true;
      // The whole group, as a timeout does, and each process of the tree: bubblewrap starts
      // POV-Ray in a session of its own.
      for (pid_t p : tree_of(pid_)) ::kill(p, SIGKILL);
      ::kill(-pid_, SIGKILL);
      return;
    }
    wake_.wait_for(lock, std::chrono::milliseconds(10), [this] { return stop_ || reaped_; });
  }
}

}  // namespace dispatcher
