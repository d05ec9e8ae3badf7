// The master's link to worker ranks over MPI. Waits with MPI_Iprobe and a short sleep: a
// blocking MPI_Recv in Open MPI spins a whole core (ENGINE-FACTS).
#pragma once

#include "dispatcher/run/link.h"

#include <mpi.h>

namespace dispatcher {

enum Tag : int { kHello = 1, kBucket, kRevoke, kStop, kResult, kFailed, kBye };

class MpiLink : public Link {
public:
  explicit MpiLink(MPI_Comm comm);
  std::vector<int> workers() const override;
  void send_bucket(int rank, const Bucket& bucket) override;
  void send_revoke(int rank, int bucket_id) override;
  void send_stop(int rank) override;
  std::optional<Message> poll() override;

private:
  MPI_Comm comm_;
  int size_;
};

// Wire formats shared by both sides.
std::vector<int> encode_bucket(const Bucket& b);
Bucket decode_bucket(const int* v);
std::vector<char> encode_result(const Message& m);
Message decode_result(const std::vector<char>& bytes, int rank);
// Waits (without spinning) for a message from `source` with `tag`; returns its size in bytes.
int wait_for(MPI_Comm comm, int source, int tag, MPI_Status* status);

}  // namespace dispatcher
