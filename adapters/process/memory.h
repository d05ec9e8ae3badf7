// The resident memory of engine processes: measured (the report's engine_peak_rss_bytes) and
// capped (engine_memory_limit). Resident memory, not address space: RLIMIT_AS counts what a
// process reserves, and engines reserve far more than they touch (measured on demo.pov:
// povray 398-469 MB of address space for 14-19 MB resident, with 1-2 threads; Blender 3.4
// 930-980 MB for 257-269 MB resident), so an address-space cap of 512 MiB would refuse a
// Blender that needs half of it. Each child's tree (the engine and what it starts: bubblewrap
// and POV-Ray) is measured every 10 ms instead, and its process group killed when the sum of
// its resident sets exceeds the limit.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

namespace dispatcher {

// Bytes resident now in `pid` and every process under it (0 once it is gone).
std::uint64_t tree_resident_bytes(pid_t pid);
// The largest peak resident set (VmHWM) of `pid` or of a process under it, in bytes.
std::uint64_t tree_peak_resident_bytes(pid_t pid);

// The largest peak resident set of any engine process this process has started: those that
// ended (as last sampled, at most 10 ms before they did) and those still running (Blender's).
std::uint64_t engine_peak_rss_bytes();

// One child's tree while it runs (Process keeps one for each child it starts): on the list of
// live engine processes, and sampled every 10 ms by a thread of its own (its peak, and with a
// limit, what it holds).
class MemoryWatch {
public:
  MemoryWatch(pid_t pid, std::uint64_t limit);  // limit 0: measured, never killed
  ~MemoryWatch();
  MemoryWatch(const MemoryWatch&) = delete;
  MemoryWatch& operator=(const MemoryWatch&) = delete;

  // waitpid(pid, status, flags) under the watch's lock, so that the watch never signals a pid
  // that was reaped (and may be reused). The child leaves the live list once reaped.
  pid_t reap(int* status, int flags);
  // SIGKILL to the child's process group unless it was reaped: safe from any thread.
  void kill_group();
  // True once the watch killed the tree for going over the limit; what it held then.
  bool exceeded() const { return exceeded_; }
  std::uint64_t resident_when_killed() const { return resident_; }
  std::uint64_t limit() const { return limit_; }
  // The largest peak resident set (VmHWM) sampled in the tree so far.
  std::uint64_t peak_resident_bytes() const { return peak_; }

private:
  void run();

  const pid_t pid_;
  const std::uint64_t limit_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false, reaped_ = false;
  std::atomic<bool> exceeded_{false};
  std::atomic<std::uint64_t> resident_{0}, peak_{0};
  std::thread thread_;
};

}  // namespace dispatcher
