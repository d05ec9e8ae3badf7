#include "dispatcher/run/worker.h"

#include "dispatcher/mpi/mpi_link.h"
#include "dispatcher/run/progress.h"
#include "dispatcher/mpi/shared_resource.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <ctime>
#include <deque>
#include <thread>
#include <unistd.h>

namespace dispatcher {
using nlohmann::json;

double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

namespace {
std::string host_name() {
  char buf[256] = {};
  gethostname(buf, sizeof buf - 1);
  return buf;
}

void send_text(const std::string& s, int tag, MPI_Comm comm) {
  MPI_Send(s.data(), int(s.size()), MPI_CHAR, 0, tag, comm);
}
}  // namespace

WorkerHello prepare_engine(Engine& engine, const EngineJob& job) {
  WorkerHello h;
  h.host = host_name();
  try {
    engine.prepare(job);
    h.ok = true;
    h.features = engine.features();
    h.notes = engine.notes();
  } catch (const std::exception& e) {
    h.error = e.what();
  }
  return h;
}

Message render_bucket(Engine& engine, const Bucket& bucket, int rank, double epoch) {
  Message m(Message::Kind::Result);
  m.rank = rank;
  m.start = now_seconds() - epoch;
  try {
    m.tile = engine.render(bucket);
    m.tile.bucket = bucket;
  } catch (const std::exception& e) {
    m.kind = Message::Kind::Failed;
    m.bucket = bucket.id;
    m.error = e.what();
    m.fatal = dynamic_cast<const FatalError*>(&e) != nullptr;
  }
  m.end = now_seconds() - epoch;
  return m;
}

void run_mpi_worker(Engine& engine, const EngineJob& job, MPI_Comm comm, double epoch) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  WorkerHello hello = prepare_engine(engine, job);
  if (job.shared_resource_follows) {
    // Every rank takes part in the broadcast, also one whose prepare failed.
    const std::vector<std::uint8_t> shared = receive_shared_resource(comm);
    if (hello.ok) try {
        engine.adopt_shared_resource(shared);
        hello.features = engine.features();
        hello.notes = engine.notes();
      } catch (const std::exception& e) {
        hello.ok = false;
        hello.error = e.what();
      }
  }
  send_text(json{{"ok", hello.ok}, {"error", hello.error}, {"host", hello.host},
                 {"features", hello.features}, {"notes", hello.notes}}.dump(),
            kHello, comm);

  std::deque<Bucket> queue;
  for (bool stop = false; !stop;) {
    // Take every message waiting: new buckets, revocations, stop.
    for (int flag = 1; flag;) {
      MPI_Status st;
      MPI_Iprobe(0, MPI_ANY_TAG, comm, &flag, &st);
      if (!flag) break;
      if (st.MPI_TAG == kBucket) {
        int v[8];
        MPI_Recv(v, 8, MPI_INT, 0, kBucket, comm, MPI_STATUS_IGNORE);
        queue.push_back(decode_bucket(v));
      } else if (st.MPI_TAG == kRevoke) {
        int id = -1;
        MPI_Recv(&id, 1, MPI_INT, 0, kRevoke, comm, MPI_STATUS_IGNORE);
        std::erase_if(queue, [id](const Bucket& b) { return b.id == id; });
      } else {
        MPI_Recv(nullptr, 0, MPI_INT, 0, st.MPI_TAG, comm, MPI_STATUS_IGNORE);
        if (st.MPI_TAG == kStop) stop = true;
      }
    }
    if (stop) break;
    if (queue.empty()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }
    Bucket b = queue.front();
    queue.pop_front();
    if (!queue.empty()) engine.upcoming({queue.begin(), queue.end()});
    Message m = render_bucket(engine, b, rank, epoch);
    if (m.kind == Message::Kind::Result) {
      auto bytes = encode_result(m);
      MPI_Send(bytes.data(), int(bytes.size()), MPI_BYTE, 0, kResult, comm);
    } else {
      send_text(json{{"bucket", m.bucket}, {"error", m.error}, {"fatal", m.fatal}}.dump(), kFailed,
                comm);
    }
  }
  send_text(json{{"engine_starts", engine.starts()}, {"cpu_seconds", process_cpu_seconds()}}.dump(),
            kBye, comm);
}

}  // namespace dispatcher
