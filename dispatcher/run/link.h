// How the master talks to its workers. Two links implement it: MPI ranks (mpi_link.cpp) and a
// worker inside the master's own process (local_link.cpp). A simulator can be a third.
#pragma once

#include "adapters/engine.h"

#include <optional>
#include <string>
#include <vector>

namespace dispatcher {

struct WorkerHello {  // sent once the engine is prepared (or failed to be)
  bool ok = false;
  std::string error;
  std::string host;
  std::vector<std::string> features;
  std::vector<std::string> notes;
};

struct WorkerBye {  // sent when the worker stops
  int engine_starts = 0;
  double cpu_seconds = 0;
};

struct Message {
  enum class Kind { Hello, Result, Failed, Bye };
  explicit Message(Kind k) : kind(k) {}
  Kind kind;
  int rank = 0;
  WorkerHello hello;
  Tile tile;              // Result
  double start = 0, end = 0;  // Result: seconds since the job's start on the rank's clock
  int bucket = -1;        // Failed
  std::string error;      // Failed
  bool fatal = false;     // Failed: retrying cannot help
  WorkerBye bye;
};

class Link {
public:
  virtual ~Link() = default;
  virtual std::vector<int> workers() const = 0;
  virtual void send_bucket(int rank, const Bucket& bucket) = 0;
  virtual void send_revoke(int rank, int bucket_id) = 0;
  virtual void send_stop(int rank) = 0;
  // The next message, or nothing after a short idle wait (never a busy spin).
  virtual std::optional<Message> poll() = 0;
};

}  // namespace dispatcher
