#include "dispatcher/mpi/shared_resource.h"

#include <algorithm>
#include <chrono>
#include <thread>

namespace dispatcher {

namespace {

// A blocking broadcast spins a core while it waits (ENGINE-FACTS), which the ranks waiting
// for rank 0's build would take from it: wait with a test and a short sleep instead.
void broadcast(void* data, int count, MPI_Datatype type, MPI_Comm comm) {
  MPI_Request request;
  MPI_Ibcast(data, count, type, 0, comm, &request);
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

// MPI counts are ints: large resources go in pieces.
void broadcast_bytes(std::vector<std::uint8_t>& bytes, MPI_Comm comm) {
  unsigned long long size = bytes.size();
  broadcast(&size, 1, MPI_UNSIGNED_LONG_LONG, comm);
  bytes.resize(size);
  constexpr std::size_t kPiece = std::size_t(1) << 30;
  for (std::size_t at = 0; at < size; at += kPiece) {
    const int n = static_cast<int>(std::min<std::size_t>(kPiece, size - at));
    broadcast(bytes.data() + at, n, MPI_BYTE, comm);
  }
}

}  // namespace

std::size_t broadcast_shared_resource(Engine& engine, const EngineJob& job, MPI_Comm comm) {
  std::vector<std::uint8_t> bytes;
  try {
    bytes = engine.shared_resource(job);
  } catch (const std::exception&) {
    bytes.clear();  // the workers meet the same problem in prepare and say what it is
  }
  broadcast_bytes(bytes, comm);
  return bytes.size();
}

void broadcast_text(std::string& text, MPI_Comm comm) {
  int n = static_cast<int>(text.size());
  broadcast(&n, 1, MPI_INT, comm);
  text.resize(static_cast<std::size_t>(n));
  broadcast(text.data(), n, MPI_CHAR, comm);
}

std::vector<std::uint8_t> receive_shared_resource(MPI_Comm comm) {
  std::vector<std::uint8_t> bytes;
  broadcast_bytes(bytes, comm);
  return bytes;
}

}  // namespace dispatcher
