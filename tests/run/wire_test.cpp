#include "dispatcher/run/wire.h"

#include <gtest/gtest.h>

using namespace dispatcher;

namespace {
Bucket bucket() {
  Bucket b;
  b.id = 7, b.frame = 12, b.rect = {32, 64, 48, 80}, b.sample_begin = 4, b.sample_end = 9;
  return b;
}
template <class T>
std::vector<std::uint8_t> bytes_of(const T& x) {
  return encode(x);
}
}  // namespace

TEST(Wire, OrdersRoundTrip) {
  for (const Order& o :
       {Order::render(bucket()), Order::revoke(42), Order::stop(), Order::stop(true)}) {
    auto bytes = encode(o);
    Order back = decode_order(bytes.data(), bytes.size());
    EXPECT_EQ(back.kind, o.kind);
    EXPECT_EQ(back.bucket, o.bucket);
    EXPECT_EQ(back.bucket_id, o.bucket_id);
    EXPECT_EQ(back.peers_lost, o.peers_lost);
  }
}

TEST(Wire, EveryMessageKindRoundTrips) {
  Message hello(Message::Kind::Hello);
  hello.hello = {true, "", "node7", 2, 1.5, {"transport_lens"}, {"a note", "another"}};
  Message refused(Message::Kind::Hello);
  refused.hello = {false, "scene.pov:3:1: no such file", "node8", 4, 0.25, {}, {}};
  Message result(Message::Kind::Result);
  result.tile.bucket = bucket();
  result.tile.channels = 4;
  result.tile.encoding = Encoding::Display;
  result.tile.pixels = {0.f, 1.5f, -2.f, 1e30f};
  result.tile.seconds = 1.25, result.tile.cpu_seconds = 2.5, result.tile.bad_samples = 3;
  result.start = 10, result.end = 11.25;
  Message failed(Message::Kind::Failed);
  failed.bucket = 9, failed.error = "povray exited with 1", failed.fatal = true;
  failed.start = 3.5, failed.end = 4.75;
  Message bye(Message::Kind::Bye);
  // Peaks above 4 GiB: the fields are 64-bit.
  bye.bye = {3, 12.5, 0.75, (std::uint64_t(5) << 30) + 123, (std::uint64_t(9) << 30) + 7, 4};
  for (const Message& m :
       {hello, refused, result, failed, bye, Message(Message::Kind::Heartbeat)}) {
    auto bytes = encode(m);
    Message back = decode_message(bytes.data(), bytes.size(), 5);
    EXPECT_EQ(back.rank, 5);
    ASSERT_EQ(back.kind, m.kind);
    EXPECT_EQ(back.hello.ok, m.hello.ok);
    EXPECT_EQ(back.hello.error, m.hello.error);
    EXPECT_EQ(back.hello.host, m.hello.host);
    EXPECT_EQ(back.hello.notes, m.hello.notes);
    EXPECT_EQ(back.hello.features, m.hello.features);
    EXPECT_EQ(back.tile.bucket, m.tile.bucket);
    EXPECT_EQ(back.tile.pixels, m.tile.pixels);
    EXPECT_EQ(back.tile.channels, m.tile.channels);
    EXPECT_EQ(back.tile.encoding, m.tile.encoding);
    EXPECT_EQ(back.tile.seconds, m.tile.seconds);
    EXPECT_EQ(back.tile.cpu_seconds, m.tile.cpu_seconds);
    EXPECT_EQ(back.tile.bad_samples, m.tile.bad_samples);
    EXPECT_EQ(back.start, m.start);
    EXPECT_EQ(back.end, m.end);
    EXPECT_EQ(back.bucket, m.kind == Message::Kind::Result ? m.tile.bucket.id : m.bucket);
    EXPECT_EQ(back.error, m.error);
    EXPECT_EQ(back.fatal, m.fatal);
    EXPECT_EQ(back.bye.engine_starts, m.bye.engine_starts);
    EXPECT_EQ(back.bye.cpu_seconds, m.bye.cpu_seconds);
    EXPECT_EQ(back.bye.load_average, m.bye.load_average);
    EXPECT_EQ(back.bye.peak_rss_bytes, m.bye.peak_rss_bytes);
    EXPECT_EQ(back.bye.engine_peak_rss_bytes, m.bye.engine_peak_rss_bytes);
    EXPECT_EQ(back.bye.cancelled_buckets, m.bye.cancelled_buckets);
    EXPECT_EQ(back.hello.cores, m.hello.cores);
    EXPECT_EQ(back.hello.load_average, m.hello.load_average);
  }
}

TEST(Wire, TruncatedBuffersAreRefusedAtEveryLength) {
  Message result(Message::Kind::Result);
  result.tile.bucket = bucket();
  result.tile.pixels.assign(30, 0.5f);
  Message bye(Message::Kind::Bye);
  bye.bye = {2, 1.5, 0.5, 1 << 20, 3 << 20};
  for (const Message& m : {result, bye}) {
    const auto bytes = encode(m);
    for (std::size_t n = 0; n < bytes.size(); ++n)
      EXPECT_THROW(decode_message(bytes.data(), n, 1), Error) << n;
  }
}

TEST(Wire, OversizedAndCorruptBuffersAreRefusedWithAMessage) {
  auto bytes = encode(Order::revoke(3));
  auto longer = bytes;
  longer.push_back(0);
  EXPECT_THROW(decode_order(longer.data(), longer.size()), Error);
  auto bad_magic = bytes;
  bad_magic[0] ^= 0xff;
  EXPECT_THROW(decode_order(bad_magic.data(), bad_magic.size()), Error);
  auto other_version = bytes;
  other_version[4] = 99;
  try {
    decode_order(other_version.data(), other_version.size());
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("wire version 99"), std::string::npos) << e.what();
  }
  // A message is not an order.
  auto bye = encode(Message(Message::Kind::Bye));
  EXPECT_THROW(decode_order(bye.data(), bye.size()), Error);
  // A pixel count larger than the buffer.
  Message result(Message::Kind::Result);
  result.tile.pixels.assign(4, 1.f);
  auto px = encode(result);
  px[px.size() - 4 * sizeof(float) - 8] = 0xff;  // the count's low byte
  EXPECT_THROW(decode_message(px.data(), px.size(), 1), Error);
}

// Found by fuzzing (tests/fuzz/wire_fuzz.cpp): a result of no pixels copied from a null
// pointer (undefined even for no bytes). It decodes to an empty tile, which the master then
// rejects for its size.
TEST(Wire, AResultWithoutPixelsDecodesToAnEmptyTile) {
  Message m(Message::Kind::Result);
  m.tile.bucket = bucket();
  const auto bytes = encode(m);
  const Message back = decode_message(bytes.data(), bytes.size(), 3);
  EXPECT_TRUE(back.tile.pixels.empty());
  EXPECT_EQ(back.tile.bucket, bucket());
  EXPECT_EQ(back.rank, 3);
}
