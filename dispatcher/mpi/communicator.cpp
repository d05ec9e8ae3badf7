#include "dispatcher/mpi/communicator.h"

#include "dispatcher/mpi/launch_check.h"
#include "dispatcher/run/wire.h"

#include <fmt/format.h>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <mutex>
#include <thread>

namespace dispatcher {

struct Communicator::Handle {
  MPI_Comm comm;
  bool owned;
  ~Handle() {
    if (owned) MPI_Comm_free(&comm);
  }
};

namespace {

constexpr int kWireTag = 17;   // every message, in the one wire format
constexpr int kStageTag = 18;  // files staged before the job starts
bool threads_ok = false;       // MPI_THREAD_MULTIPLE was granted

// The sleep between two probes that found nothing: 1 ms after a message, doubling up to 8 ms
// while nothing comes. Every wake-up costs a system call or two, which on a virtual machine
// is tens of microseconds; an idle master or worker wakes 125 times a second, not 500, and a
// busy one answers within a millisecond. (Workers hold prefetched buckets, so a few
// milliseconds before the master hears of a result cost no rendering.)
class Backoff {
public:
  void idle() {
    std::this_thread::sleep_for(sleep_);
    sleep_ = std::min(2 * sleep_, std::chrono::microseconds(8000));
  }
  void reset() { sleep_ = std::chrono::microseconds(1000); }

private:
  std::chrono::microseconds sleep_{1000};
};

// Waits for `request` asleep between tests, never spinning: Open MPI's blocking calls poll
// the shared-memory queues at full speed, and a worker's main thread spinning in a send that
// waits for rank 0 to come round takes a core from its own render threads.
void wait(MPI_Request& request) {
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void bcast(void* data, int count, MPI_Datatype type, MPI_Comm comm, int root = 0) {
  MPI_Request request;
  MPI_Ibcast(data, count, type, root, comm, &request);
  wait(request);
}

// Receives the message `status` announced (a probe found it) as bytes.
std::vector<std::uint8_t> receive_bytes(MPI_Comm comm, const MPI_Status& status) {
  int n = 0;
  MPI_Get_count(&status, MPI_BYTE, &n);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(std::max(0, n)));
  MPI_Request request;
  MPI_Irecv(bytes.data(), n, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG, comm, &request);
  wait(request);
  return bytes;
}

void send_bytes(const std::vector<std::uint8_t>& bytes, int rank, MPI_Comm comm) {
  MPI_Request request;
  MPI_Isend(bytes.data(), int(bytes.size()), MPI_BYTE, rank, kWireTag, comm, &request);
  wait(request);
}

class MpiLink : public Link {
public:
  MpiLink(MPI_Comm comm, int size) : comm_(comm), size_(size) {}
  std::vector<int> workers() const override {
    std::vector<int> w;
    for (int r = 1; r < size_; ++r) w.push_back(r);
    return w;
  }
  void send(int rank, const Order& order) override { send_bytes(encode(order), rank, comm_); }
  std::optional<Message> poll() override {
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, comm_, &flag, &st);
    if (!flag) {
      backoff_.idle();
      return std::nullopt;
    }
    backoff_.reset();
    const auto bytes = receive_bytes(comm_, st);
    if (st.MPI_TAG != kWireTag) return std::nullopt;  // not ours: dropped, it cannot block
    try {
      return decode_message(bytes.data(), bytes.size(), st.MPI_SOURCE);
    } catch (const Error& e) {  // a corrupt message is reported, never merged
      std::fprintf(stderr, "dispatcher: rank %d: %s (dropped)\n", st.MPI_SOURCE, e.what());
      return std::nullopt;
    }
  }

private:
  MPI_Comm comm_;
  int size_;
  Backoff backoff_;
};

// The worker's end. A heartbeat thread says "alive" every second while the loop renders, so
// the master can tell a slow bucket from a dead rank (MPI_THREAD_MULTIPLE).
class MpiPort : public WorkerPort {
public:
  explicit MpiPort(MPI_Comm comm) : comm_(comm) {
    if (!threads_ok) return;
    heartbeat_ = std::thread([this] {
      const auto beat = encode(Message(Message::Kind::Heartbeat));
      std::unique_lock lock(mutex_);
      while (!quiet_.wait_for(lock, std::chrono::seconds(1), [this] { return stopping_; }))
        send_bytes(beat, 0, comm_);
    });
  }
  ~MpiPort() override { silence(); }
  std::optional<Order> receive(bool wait) override {
    for (;;) {
      progress();
      int flag = 0;
      MPI_Status st;
      MPI_Iprobe(0, MPI_ANY_TAG, comm_, &flag, &st);
      if (flag) {
        backoff_.reset();
        const auto bytes = receive_bytes(comm_, st);
        if (st.MPI_TAG == kWireTag) return decode_order(bytes.data(), bytes.size());
        continue;
      }
      if (!wait) return std::nullopt;
      backoff_.idle();
    }
  }
  // A result leaves while the next bucket renders: a message larger than the eager limit
  // cannot leave before rank 0 posts its receive, up to a backoff's sleep later, and a
  // worker waiting for that would idle for it on every bucket.
  void send(const Message& m) override {
    if (m.kind != Message::Kind::Bye) {
      leaving_.push_back({encode(m), MPI_REQUEST_NULL});
      Leaving& l = leaving_.back();
      MPI_Isend(l.bytes.data(), int(l.bytes.size()), MPI_BYTE, 0, kWireTag, comm_, &l.request);
      progress();
      return;
    }
    silence();  // the farewell is the last message
    for (Leaving& l : leaving_) wait(l.request);
    leaving_.clear();
    send_bytes(encode(m), 0, comm_);
  }
  bool progress() override {
    while (!leaving_.empty()) {
      int done = 0;
      MPI_Test(&leaving_.front().request, &done, MPI_STATUS_IGNORE);
      if (!done) break;
      leaving_.pop_front();
    }
    return !leaving_.empty();
  }

private:
  struct Leaving {
    std::vector<std::uint8_t> bytes;  // kept until the send completes
    MPI_Request request;
  };
  void silence() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    quiet_.notify_all();
    if (heartbeat_.joinable()) heartbeat_.join();
  }
  MPI_Comm comm_;
  std::mutex mutex_;
  std::condition_variable quiet_;
  bool stopping_ = false;
  std::thread heartbeat_;
  Backoff backoff_;
  std::deque<Leaving> leaving_;  // sends posted, oldest first
};

}  // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
  init_mpi(&argc, &argv);  // also refuses a launch that would make singletons
  int provided = 0;
  MPI_Query_thread(&provided);
  threads_ok = provided >= MPI_THREAD_MULTIPLE;
  if (!threads_ok)
    std::fprintf(stderr,
                 "dispatcher: this MPI library gives no MPI_THREAD_MULTIPLE (level %d): "
                 "no heartbeats, so keep rank_timeout above the longest bucket\n",
                 provided);
}

MpiSession::~MpiSession() { MPI_Finalize(); }

Communicator::Communicator(std::unique_ptr<Handle> handle) : handle_(std::move(handle)) {
  MPI_Comm_rank(handle_->comm, &rank_);
  MPI_Comm_size(handle_->comm, &size_);
}
Communicator::Communicator(Communicator&&) noexcept = default;
Communicator::~Communicator() = default;

Communicator Communicator::world() {
  return Communicator(std::unique_ptr<Handle>(new Handle{MPI_COMM_WORLD, false}));
}

Communicator Communicator::duplicate() const {
  MPI_Comm dup;
  MPI_Comm_dup(handle_->comm, &dup);
  return Communicator(std::unique_ptr<Handle>(new Handle{dup, true}));
}

void Communicator::barrier() const {
  MPI_Request request;
  MPI_Ibarrier(handle_->comm, &request);
  wait(request);
}

int Communicator::max(int value) const {
  MPI_Request request;
  int out = value;
  MPI_Iallreduce(&value, &out, 1, MPI_INT, MPI_MAX, handle_->comm, &request);
  wait(request);
  return out;
}

double Communicator::sum_at_root(double value) const {
  MPI_Request request;
  double out = 0;
  MPI_Ireduce(&value, &out, 1, MPI_DOUBLE, MPI_SUM, 0, handle_->comm, &request);
  wait(request);
  return out;
}

void Communicator::broadcast(int& value, int root) const {
  bcast(&value, 1, MPI_INT, handle_->comm, root);
}

void Communicator::broadcast(std::string& text, int root) const {
  int n = static_cast<int>(text.size());
  broadcast(n, root);
  text.resize(static_cast<std::size_t>(n));
  bcast(text.data(), n, MPI_CHAR, handle_->comm, root);
}

void Communicator::broadcast(std::vector<int>& values) const {
  int n = static_cast<int>(values.size());
  broadcast(n);
  values.resize(static_cast<std::size_t>(n));
  bcast(values.data(), n, MPI_INT, handle_->comm);
}

void Communicator::broadcast(std::vector<std::uint8_t>& bytes) const {
  unsigned long long size = bytes.size();
  bcast(&size, 1, MPI_UNSIGNED_LONG_LONG, handle_->comm);
  bytes.resize(size);
  constexpr std::size_t kPiece = std::size_t(1) << 30;  // MPI counts are ints
  for (std::size_t at = 0; at < size; at += kPiece) {
    const int n = static_cast<int>(std::min<std::size_t>(kPiece, size - at));
    bcast(bytes.data() + at, n, MPI_BYTE, handle_->comm);
  }
}

std::vector<std::string> Communicator::gather(const std::string& text) const {
  int n = static_cast<int>(text.size());
  std::vector<int> sizes(rank_ == 0 ? size_ : 0), offsets(sizes.size());
  MPI_Request request;
  MPI_Igather(&n, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, handle_->comm, &request);
  wait(request);
  std::string all;
  if (rank_ == 0) {
    for (int r = 1; r < size_; ++r) offsets[r] = offsets[r - 1] + sizes[r - 1];
    all.resize(size_ ? std::size_t(offsets.back() + sizes.back()) : 0);
  }
  MPI_Igatherv(text.data(), n, MPI_CHAR, all.data(), sizes.data(), offsets.data(), MPI_CHAR, 0,
               handle_->comm, &request);
  wait(request);
  std::vector<std::string> out;
  for (int r = 0; r < int(sizes.size()); ++r) out.push_back(all.substr(offsets[r], sizes[r]));
  return out;
}

void Communicator::send(int rank, const std::vector<std::uint8_t>& bytes) const {
  unsigned long long size = bytes.size();
  MPI_Request request;
  MPI_Isend(&size, 1, MPI_UNSIGNED_LONG_LONG, rank, kStageTag, handle_->comm, &request);
  wait(request);
  constexpr std::size_t kPiece = std::size_t(1) << 30;  // MPI counts are ints
  for (std::size_t at = 0; at < bytes.size(); at += kPiece) {
    const int n = static_cast<int>(std::min<std::size_t>(kPiece, bytes.size() - at));
    MPI_Isend(bytes.data() + at, n, MPI_BYTE, rank, kStageTag, handle_->comm, &request);
    wait(request);
  }
}

std::vector<std::uint8_t> Communicator::receive_from(int rank) const {
  unsigned long long size = 0;
  MPI_Request request;
  MPI_Irecv(&size, 1, MPI_UNSIGNED_LONG_LONG, rank, kStageTag, handle_->comm, &request);
  wait(request);
  std::vector<std::uint8_t> bytes(size);
  constexpr std::size_t kPiece = std::size_t(1) << 30;
  for (std::size_t at = 0; at < bytes.size(); at += kPiece) {
    const int n = static_cast<int>(std::min<std::size_t>(kPiece, bytes.size() - at));
    MPI_Irecv(bytes.data() + at, n, MPI_BYTE, rank, kStageTag, handle_->comm, &request);
    wait(request);
  }
  return bytes;
}

namespace {
// This host's ranks (MPI's shared-memory split): how many, and which world ranks.
std::vector<int> ranks_on_this_host(MPI_Comm comm, int rank) {
  MPI_Comm local;
  MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &local);
  int local_size = 1;
  MPI_Comm_size(local, &local_size);
  MPI_Group world_group, local_group;
  MPI_Comm_group(comm, &world_group);
  MPI_Comm_group(local, &local_group);
  std::vector<int> local_ranks(static_cast<std::size_t>(local_size)), world(local_ranks.size());
  for (int i = 0; i < local_size; ++i) local_ranks[i] = i;
  MPI_Group_translate_ranks(local_group, local_size, local_ranks.data(), world_group, world.data());
  MPI_Group_free(&world_group);
  MPI_Group_free(&local_group);
  MPI_Comm_free(&local);
  return world;
}
}  // namespace

int Communicator::renderers_on_this_host() const {
  const std::vector<int> here = ranks_on_this_host(handle_->comm, rank_);
  const bool master_here = std::find(here.begin(), here.end(), 0) != here.end();
  return int(here.size()) - (size_ > 1 && master_here ? 1 : 0);
}

int Communicator::first_rank_on_this_host() const {
  const std::vector<int> here = ranks_on_this_host(handle_->comm, rank_);
  return *std::min_element(here.begin(), here.end());
}

std::unique_ptr<Link> Communicator::master_link() const {
  return std::make_unique<MpiLink>(handle_->comm, size_);
}

std::unique_ptr<WorkerPort> Communicator::worker_port() const {
  return std::make_unique<MpiPort>(handle_->comm);
}

}  // namespace dispatcher
