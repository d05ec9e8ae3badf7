#include "dispatcher/mpi/mpi_link.h"

#include <nlohmann/json.hpp>

#include <cstring>
#include <thread>

namespace dispatcher {
using nlohmann::json;

namespace {

constexpr auto kIdle = std::chrono::milliseconds(2);

struct ResultHeader {
  int bucket[8];
  int channels;
  int encoding;
  double seconds, start, end;
  long long bad_samples;
};

std::string recv_text(MPI_Comm comm, const MPI_Status& st) {
  int n = 0;
  MPI_Get_count(&st, MPI_CHAR, &n);
  std::string s(size_t(n), '\0');
  MPI_Recv(s.data(), n, MPI_CHAR, st.MPI_SOURCE, st.MPI_TAG, comm, MPI_STATUS_IGNORE);
  return s;
}

}  // namespace

std::vector<int> encode_bucket(const Bucket& b) {
  return {b.id, b.frame, b.rect.x0, b.rect.y0, b.rect.x1, b.rect.y1, b.sample_begin, b.sample_end};
}

Bucket decode_bucket(const int* v) {
  Bucket b;
  b.id = v[0], b.frame = v[1];
  b.rect = {v[2], v[3], v[4], v[5]};
  b.sample_begin = v[6], b.sample_end = v[7];
  return b;
}

std::vector<char> encode_result(const Message& m) {
  ResultHeader h{};
  auto ints = encode_bucket(m.tile.bucket);
  std::copy(ints.begin(), ints.end(), h.bucket);
  h.channels = m.tile.channels;
  h.encoding = int(m.tile.encoding);
  h.seconds = m.tile.seconds, h.start = m.start, h.end = m.end;
  h.bad_samples = m.tile.bad_samples;
  std::vector<char> bytes(sizeof h + m.tile.pixels.size() * sizeof(float));
  std::memcpy(bytes.data(), &h, sizeof h);
  std::memcpy(bytes.data() + sizeof h, m.tile.pixels.data(), m.tile.pixels.size() * sizeof(float));
  return bytes;
}

Message decode_result(const std::vector<char>& bytes, int rank) {
  Message m(Message::Kind::Result);
  m.rank = rank;
  ResultHeader h;
  std::memcpy(&h, bytes.data(), sizeof h);
  m.tile.bucket = decode_bucket(h.bucket);
  m.tile.channels = h.channels;
  m.tile.encoding = Encoding(h.encoding);
  m.tile.seconds = h.seconds, m.start = h.start, m.end = h.end;
  m.tile.bad_samples = h.bad_samples;
  m.tile.pixels.resize((bytes.size() - sizeof h) / sizeof(float));
  std::memcpy(m.tile.pixels.data(), bytes.data() + sizeof h, m.tile.pixels.size() * sizeof(float));
  return m;
}

int wait_for(MPI_Comm comm, int source, int tag, MPI_Status* st) {
  for (int flag = 0;;) {
    MPI_Iprobe(source, tag, comm, &flag, st);
    if (flag) break;
    std::this_thread::sleep_for(kIdle);
  }
  int n = 0;
  MPI_Get_count(st, MPI_BYTE, &n);
  return n;
}

MpiLink::MpiLink(MPI_Comm comm) : comm_(comm) { MPI_Comm_size(comm, &size_); }

std::vector<int> MpiLink::workers() const {
  std::vector<int> w;
  for (int r = 1; r < size_; ++r) w.push_back(r);
  return w;
}

void MpiLink::send_bucket(int rank, const Bucket& bucket) {
  auto v = encode_bucket(bucket);
  MPI_Send(v.data(), int(v.size()), MPI_INT, rank, kBucket, comm_);
}

void MpiLink::send_revoke(int rank, int bucket_id) {
  MPI_Send(&bucket_id, 1, MPI_INT, rank, kRevoke, comm_);
}

void MpiLink::send_stop(int rank) { MPI_Send(nullptr, 0, MPI_INT, rank, kStop, comm_); }

std::optional<Message> MpiLink::poll() {
  int flag = 0;
  MPI_Status st;
  MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, comm_, &flag, &st);
  if (!flag) {
    std::this_thread::sleep_for(kIdle);
    return std::nullopt;
  }
  const int rank = st.MPI_SOURCE;
  switch (st.MPI_TAG) {
    case kHello: {
      json j = json::parse(recv_text(comm_, st));
      Message m(Message::Kind::Hello);
      m.rank = rank;
      m.hello.ok = j.at("ok");
      m.hello.error = j.at("error");
      m.hello.host = j.at("host");
      m.hello.features = j.at("features").get<std::vector<std::string>>();
      m.hello.notes = j.at("notes").get<std::vector<std::string>>();
      return m;
    }
    case kResult: {
      int n = 0;
      MPI_Get_count(&st, MPI_BYTE, &n);
      std::vector<char> bytes(static_cast<size_t>(n));
      MPI_Recv(bytes.data(), n, MPI_BYTE, rank, kResult, comm_, MPI_STATUS_IGNORE);
      return decode_result(bytes, rank);
    }
    case kFailed: {
      json j = json::parse(recv_text(comm_, st));
      Message m(Message::Kind::Failed);
      m.rank = rank;
      m.bucket = j.at("bucket");
      m.error = j.at("error");
      m.fatal = j.at("fatal");
      return m;
    }
    case kBye: {
      json j = json::parse(recv_text(comm_, st));
      Message m(Message::Kind::Bye);
      m.rank = rank;
      m.bye.engine_starts = j.at("engine_starts");
      m.bye.cpu_seconds = j.at("cpu_seconds");
      return m;
    }
    default: {  // not ours: drop it so it cannot block the queue
      int n = 0;
      MPI_Get_count(&st, MPI_BYTE, &n);
      std::vector<char> junk(static_cast<size_t>(n));
      MPI_Recv(junk.data(), n, MPI_BYTE, rank, st.MPI_TAG, comm_, MPI_STATUS_IGNORE);
      return std::nullopt;
    }
  }
}

}  // namespace dispatcher
