#include "dispatcher/run/wire.h"

#include <fmt/format.h>

#include <bit>
#include <cstring>

namespace dispatcher {

static_assert(std::endian::native == std::endian::little, "the wire format is little-endian");

namespace {

constexpr std::uint32_t kMagic = 0x57505344;  // "DSPW"
constexpr std::size_t kHeader = 4 + 2 + 1 + 1 + 8;
enum Family : std::uint8_t { kOrder = 1, kMessage = 2 };

class Writer {
public:
  template <class T>
  void put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof v);
  }
  void str(const std::string& s) {
    put<std::uint32_t>(std::uint32_t(s.size()));
    bytes.insert(bytes.end(), s.begin(), s.end());
  }
  void strs(const std::vector<std::string>& v) {
    put<std::uint32_t>(std::uint32_t(v.size()));
    for (auto& s : v) str(s);
  }
  void floats(const std::vector<float>& v) {
    put<std::uint64_t>(v.size());
    const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());
    bytes.insert(bytes.end(), p, p + v.size() * sizeof(float));
  }
  void bucket(const Bucket& b) {
    for (int v :
         {b.id, b.frame, b.rect.x0, b.rect.y0, b.rect.x1, b.rect.y1, b.sample_begin, b.sample_end})
      put<std::int32_t>(v);
  }
  std::vector<std::uint8_t> bytes;
};

class Reader {
public:
  Reader(const std::uint8_t* data, std::size_t size) : p_(data), left_(size) {}
  template <class T>
  T get() {
    need(sizeof(T), "a field");
    T v;
    std::memcpy(&v, p_, sizeof v);
    p_ += sizeof v, left_ -= sizeof v;
    return v;
  }
  std::string str() {
    const auto n = get<std::uint32_t>();
    need(n, "a string");
    std::string s(reinterpret_cast<const char*>(p_), n);
    p_ += n, left_ -= n;
    return s;
  }
  std::vector<std::string> strs() {
    const auto n = get<std::uint32_t>();
    need(std::size_t(n) * 4, "a list of strings");
    std::vector<std::string> v;
    for (std::uint32_t i = 0; i < n; ++i) v.push_back(str());
    return v;
  }
  std::vector<float> floats() {
    const auto n = get<std::uint64_t>();
    if (n > left_ / sizeof(float)) fail(fmt::format("{} pixel values", n));
    std::vector<float> v(n);
    if (n) std::memcpy(v.data(), p_, n * sizeof(float));  // no pixels: data() may be null
    p_ += n * sizeof(float), left_ -= n * sizeof(float);
    return v;
  }
  Bucket bucket() {
    Bucket b;
    b.id = get<std::int32_t>(), b.frame = get<std::int32_t>();
    b.rect.x0 = get<std::int32_t>(), b.rect.y0 = get<std::int32_t>();
    b.rect.x1 = get<std::int32_t>(), b.rect.y1 = get<std::int32_t>();
    b.sample_begin = get<std::int32_t>(), b.sample_end = get<std::int32_t>();
    return b;
  }
  void done() const {
    if (left_) fail(fmt::format("{} bytes after the end", left_));
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(fmt::format("malformed message: {} do not fit in the {} bytes left", what, left_));
  }

private:
  void need(std::size_t n, const char* what) const {
    if (n > left_) fail(fmt::format("{} of {} bytes", what, n));
  }
  const std::uint8_t* p_;
  std::size_t left_;
};

std::vector<std::uint8_t> framed(Family family, int kind, const Writer& payload) {
  Writer w;
  w.put<std::uint32_t>(kMagic);
  w.put<std::uint16_t>(kWireVersion);
  w.put<std::uint8_t>(family);
  w.put<std::uint8_t>(std::uint8_t(kind));
  w.put<std::uint64_t>(payload.bytes.size());
  w.bytes.insert(w.bytes.end(), payload.bytes.begin(), payload.bytes.end());
  return std::move(w.bytes);
}

// Checks the header; returns the kind and leaves `r` on the payload.
int unframe(Reader& r, std::size_t size, Family family, int kinds) {
  if (size < kHeader)
    throw Error(
        fmt::format("malformed message: {} bytes, shorter than its {}-byte header", size, kHeader));
  if (size > kWireMaxBytes)
    throw Error(
        fmt::format("malformed message: {} bytes, more than the {} allowed", size, kWireMaxBytes));
  if (r.get<std::uint32_t>() != kMagic) throw Error("malformed message: not a dispatcher message");
  const auto version = r.get<std::uint16_t>();
  if (version != kWireVersion)
    throw Error(
        fmt::format("message of wire version {}, this build speaks {}: run the same "
                    "dispatcher build on every rank",
                    version, kWireVersion));
  const auto fam = r.get<std::uint8_t>();
  const int kind = r.get<std::uint8_t>();
  const auto payload = r.get<std::uint64_t>();
  if (fam != family || kind >= kinds)
    throw Error(fmt::format("malformed message: unexpected family {} kind {}", int(fam), kind));
  if (payload != size - kHeader)
    throw Error(fmt::format("malformed message: header says {} payload bytes, {} arrived", payload,
                            size - kHeader));
  return kind;
}

}  // namespace

std::vector<std::uint8_t> encode(const Order& o) {
  Writer w;
  if (o.kind == Order::Kind::Bucket) w.bucket(o.bucket);
  if (o.kind == Order::Kind::Revoke) w.put<std::int32_t>(o.bucket_id);
  if (o.kind == Order::Kind::Stop) w.put<std::uint8_t>(o.peers_lost);
  return framed(kOrder, int(o.kind), w);
}

Order decode_order(const std::uint8_t* data, std::size_t size) {
  Reader r(data, size);
  Order o;
  o.kind = Order::Kind(unframe(r, size, kOrder, 3));
  if (o.kind == Order::Kind::Bucket) o.bucket = r.bucket(), o.bucket_id = o.bucket.id;
  if (o.kind == Order::Kind::Revoke) o.bucket_id = r.get<std::int32_t>();
  if (o.kind == Order::Kind::Stop) o.peers_lost = r.get<std::uint8_t>() != 0;
  r.done();
  return o;
}

std::vector<std::uint8_t> encode(const Message& m) {
  Writer w;
  switch (m.kind) {
    case Message::Kind::Hello:
      w.put<std::uint8_t>(m.hello.ok);
      w.str(m.hello.error);
      w.str(m.hello.host);
      w.put<std::int32_t>(m.hello.cores);
      w.put<double>(m.hello.load_average);
      w.strs(m.hello.features);
      w.strs(m.hello.notes);
      break;
    case Message::Kind::Result:
      w.bucket(m.tile.bucket);
      w.put<std::int32_t>(m.tile.channels);
      w.put<std::uint8_t>(std::uint8_t(m.tile.encoding));
      w.put<double>(m.tile.seconds);
      w.put<double>(m.tile.cpu_seconds);
      w.put<double>(m.start);
      w.put<double>(m.end);
      w.put<std::int64_t>(m.tile.bad_samples);
      w.floats(m.tile.pixels);
      break;
    case Message::Kind::Failed:
      w.put<std::int32_t>(m.bucket);
      w.str(m.error);
      w.put<std::uint8_t>(m.fatal);
      w.put<double>(m.start);
      w.put<double>(m.end);
      break;
    case Message::Kind::Bye:
      w.put<std::int32_t>(m.bye.engine_starts);
      w.put<double>(m.bye.cpu_seconds);
      w.put<double>(m.bye.load_average);
      w.put<std::uint64_t>(m.bye.peak_rss_bytes);
      w.put<std::uint64_t>(m.bye.engine_peak_rss_bytes);
      w.put<std::int32_t>(m.bye.cancelled_buckets);
      break;
    case Message::Kind::Heartbeat:
      break;
  }
  return framed(kMessage, int(m.kind), w);
}

Message decode_message(const std::uint8_t* data, std::size_t size, int rank) {
  Reader r(data, size);
  Message m(Message::Kind(unframe(r, size, kMessage, 5)));
  m.rank = rank;
  switch (m.kind) {
    case Message::Kind::Hello:
      m.hello.ok = r.get<std::uint8_t>() != 0;
      m.hello.error = r.str();
      m.hello.host = r.str();
      m.hello.cores = r.get<std::int32_t>();
      m.hello.load_average = r.get<double>();
      m.hello.features = r.strs();
      m.hello.notes = r.strs();
      break;
    case Message::Kind::Result: {
      m.tile.bucket = r.bucket();
      m.tile.channels = r.get<std::int32_t>();
      const int encoding = r.get<std::uint8_t>();
      if (encoding > 1) r.fail(fmt::format("encoding {}", encoding));
      m.tile.encoding = Encoding(encoding);
      m.tile.seconds = r.get<double>();
      m.tile.cpu_seconds = r.get<double>();
      m.start = r.get<double>();
      m.end = r.get<double>();
      m.tile.bad_samples = r.get<std::int64_t>();
      m.tile.pixels = r.floats();
      m.bucket = m.tile.bucket.id;
      break;
    }
    case Message::Kind::Failed:
      m.bucket = r.get<std::int32_t>();
      m.error = r.str();
      m.fatal = r.get<std::uint8_t>() != 0;
      m.start = r.get<double>();
      m.end = r.get<double>();
      break;
    case Message::Kind::Bye:
      m.bye.engine_starts = r.get<std::int32_t>();
      m.bye.cpu_seconds = r.get<double>();
      m.bye.load_average = r.get<double>();
      m.bye.peak_rss_bytes = r.get<std::uint64_t>();
      m.bye.engine_peak_rss_bytes = r.get<std::uint64_t>();
      m.bye.cancelled_buckets = r.get<std::int32_t>();
      break;
    case Message::Kind::Heartbeat:
      break;
  }
  r.done();
  return m;
}

}  // namespace dispatcher
