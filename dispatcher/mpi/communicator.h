// The only door to MPI: a communicator with the few collectives the dispatcher uses, and the
// master's link and the worker's port over it. Nothing outside dispatcher/mpi includes <mpi.h>.
// Every wait here is a test and a short sleep: a blocking MPI call spins a whole core in Open
// MPI (ENGINE-FACTS), which a 2-core host cannot spare.
#pragma once

#include "dispatcher/run/link.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace dispatcher {

// MPI_Init and MPI_Finalize around main's scope. Started without mpirun, a singleton that
// needs no daemon (nor ssh) to start.
class MpiSession {
public:
  MpiSession(int& argc, char**& argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
};

class Communicator {
public:
  static Communicator world();
  Communicator(const Communicator&) = delete;
  Communicator(Communicator&&) noexcept;
  ~Communicator();  // frees a duplicate

  int rank() const { return rank_; }
  int size() const { return size_; }
  // A communicator of its own with the same ranks: nothing of one run reaches the next.
  Communicator duplicate() const;

  void barrier() const;
  int max(int value) const;                // on every rank
  double sum_at_root(double value) const;  // on rank 0
  // Rank 0's value (the root's) on every rank.
  void broadcast(int& value, int root = 0) const;
  void broadcast(std::string& text, int root = 0) const;
  void broadcast(std::vector<int>& values) const;
  void broadcast(std::vector<std::uint8_t>& bytes) const;

  // Every rank's text, in rank order, on rank 0 (empty elsewhere).
  std::vector<std::string> gather(const std::string& text) const;
  // Point to point, outside the master's wire (staging files before the job starts).
  void send(int rank, const std::vector<std::uint8_t>& bytes) const;
  std::vector<std::uint8_t> receive_from(int rank) const;

  // Ranks that render on this host (the master's rank excluded when there are workers).
  int renderers_on_this_host() const;
  // The lowest rank on this host: the one that receives what the host is sent.
  int first_rank_on_this_host() const;

  std::unique_ptr<Link> master_link() const;        // rank 0's end
  std::unique_ptr<WorkerPort> worker_port() const;  // the other ranks' end

private:
  struct Handle;
  explicit Communicator(std::unique_ptr<Handle> handle);
  std::unique_ptr<Handle> handle_;
  int rank_ = 0, size_ = 1;
};

}  // namespace dispatcher
