// How the master talks to its workers: orders go out, messages come back. Links implement it
// for MPI ranks (dispatcher/mpi/mpi_link.*), for a worker thread in the master's own process
// (local_link.*), and for the simulator's virtual ranks.
#pragma once

#include "adapters/engine.h"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace dispatcher {

// Master -> worker.
struct Order {
  enum class Kind { Bucket, Revoke, Stop };
  Kind kind = Kind::Stop;
  Bucket bucket;            // Bucket
  int bucket_id = -1;       // Revoke
  bool peers_lost = false;  // Stop: a rank died, so the job ends without finalizing MPI
  static Order render(const Bucket& b) { return {Kind::Bucket, b, b.id, false}; }
  static Order revoke(int id) { return {Kind::Revoke, {}, id, false}; }
  static Order stop(bool peers_lost = false) { return {Kind::Stop, {}, -1, peers_lost}; }
};

struct WorkerHello {  // sent once the engine is prepared (or failed to be)
  bool ok = false;
  std::string error;
  std::string host;
  int cores = 0;            // of the host
  double load_average = 0;  // the host's over the last minute, when the engine was ready
  std::vector<std::string> features;
  std::vector<std::string> notes;
};

struct WorkerBye {  // sent when the worker stops
  int engine_starts = 0;
  double cpu_seconds = 0;
  double load_average = 0;                  // the host's over the last minute, at the end
  std::uint64_t peak_rss_bytes = 0;         // the rank's own peak resident set (getrusage)
  std::uint64_t engine_peak_rss_bytes = 0;  // its largest engine process's (0: none ran)
  int cancelled_buckets = 0;                // renders stopped by a revoke or the stop
};

// Worker -> master.
struct Message {
  enum class Kind { Hello, Result, Failed, Bye, Heartbeat };
  explicit Message(Kind k = Kind::Bye) : kind(k) {}
  Kind kind;
  int rank = 0;
  WorkerHello hello;
  Tile tile;                  // Result
  double start = 0, end = 0;  // Result, Failed: seconds since the job's start on the rank's clock
  int bucket = -1;            // Failed
  std::string error;          // Failed
  bool fatal = false;         // Failed: retrying cannot help
  WorkerBye bye;
};

class Link {
public:
  virtual ~Link() = default;
  virtual std::vector<int> workers() const = 0;
  virtual void send(int rank, const Order& order) = 0;
  // The next message, or nothing after a short idle wait (never a busy spin).
  virtual std::optional<Message> poll() = 0;
  // True when no message can ever arrive again (a simulation with no events left).
  virtual bool idle() const { return false; }
};

// The worker's end: what the worker loop (worker.h) reads orders from and sends messages to.
class WorkerPort {
public:
  virtual ~WorkerPort() = default;
  // The next order; with `wait`, waits for one (without spinning), else nothing when none is
  // queued.
  virtual std::optional<Order> receive(bool wait) = 0;
  // Sends in order; may return before the message has left (a result the master has not come
  // round to take), which progress() then moves on. The farewell (Bye) leaves after all.
  virtual void send(const Message& message) = 0;
  // Moves messages still leaving on; true while some are.
  virtual bool progress() { return false; }
};

}  // namespace dispatcher
