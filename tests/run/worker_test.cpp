// The worker loop through a fake port and a fake engine.
#include "dispatcher/run/worker.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <thread>

using namespace dispatcher;

namespace {

class FakeEngine : public Engine {
public:
  Capabilities capabilities(const EngineJob&) const override { return {}; }
  using Engine::prepare;
  void prepare(const EngineJob&, const Resources& r) override {
    if (fail_prepare) throw Error("scene.pov:1:1: bad");
    got_resource = r.find("map") != nullptr;
  }
  Tile render(const Bucket& b) override {
    rendered.push_back(b.id);
    ++started;
    if (b.id == 6) {  // slow: until cancelled, for up to 20 s
      for (int i = 0; i < 2000 && !cancelled; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (cancelled) throw Cancelled("cancelled");
    }
    if (b.id == 7) {  // waits (up to 5 s) for a hint of a bucket that arrives meanwhile
      for (int i = 0; i < 500 && hints == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      hinted_during_render = hints > 0;
    }
    if (b.id == 3) throw Error("crashed");
    if (b.id == 4) throw FatalError("bad scene");
    Tile t;
    t.pixels.assign(size_t(b.rect.area()) * 3, float(b.id));
    return t;
  }
  void upcoming(const std::vector<Bucket>& next) override {
    hinted.push_back(next.size());
    ++hints;
  }
  void cancel() override { cancelled = true; }
  std::atomic<bool> cancelled{false};
  std::atomic<int> started{0}, hints{0};
  std::atomic<bool> hinted_during_render{false};
  bool fail_prepare = false, got_resource = false;
  std::vector<int> rendered;
  std::vector<std::size_t> hinted;
};

// Orders given in rounds: each receive(wait=true) starts the next round.
class FakePort : public WorkerPort {
public:
  std::deque<std::vector<Order>> rounds;
  std::deque<Order> now;
  std::deque<Order> later;  // one per receive(wait=false) that finds nothing else, once a
                            // render has started (*started > 0): mid-render
  const std::atomic<int>* started = nullptr;
  std::vector<Message> sent;
  std::optional<Order> receive(bool wait) override {
    if (now.empty() && wait && !rounds.empty()) {
      now.assign(rounds.front().begin(), rounds.front().end());
      rounds.pop_front();
    }
    if (now.empty()) {
      if (wait) return Order::stop();  // the test ran out of orders
      if (later.empty() || !started || *started == 0) return std::nullopt;
      Order o = later.front();
      later.pop_front();
      return o;
    }
    Order o = now.front();
    now.pop_front();
    return o;
  }
  void send(const Message& m) override { sent.push_back(m); }
};

Bucket bucket(int id) {
  Bucket b;
  b.id = id, b.rect = {0, 0, 2, 2};
  return b;
}

}  // namespace

TEST(WorkerLoop, RendersInOrderHintsAndSaysHelloAndBye) {
  FakeEngine engine;
  FakePort port;
  port.rounds = {{Order::render(bucket(0)), Order::render(bucket(1)), Order::render(bucket(2))},
                 {Order::stop()}};
  Resources res;
  res.items["map"] = {1, 2};
  run_worker(engine, {}, res, port, 4, 0);
  EXPECT_TRUE(engine.got_resource);
  EXPECT_EQ(engine.rendered, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(engine.hinted, (std::vector<std::size_t>{2, 1}));
  ASSERT_EQ(port.sent.size(), 5u);
  EXPECT_EQ(port.sent.front().kind, Message::Kind::Hello);
  EXPECT_TRUE(port.sent.front().hello.ok);
  EXPECT_EQ(port.sent[2].tile.bucket, bucket(1));
  EXPECT_EQ(port.sent[2].rank, 4);
  EXPECT_EQ(port.sent.back().kind, Message::Kind::Bye);
}

// A bucket that arrives while another renders is hinted at once (POV-Ray starts it then), not
// when the one in progress ends.
TEST(WorkerLoop, ABucketArrivingMidRenderIsHintedAtOnce) {
  FakeEngine engine;
  FakePort port;
  port.rounds = {{Order::render(bucket(7))}, {Order::stop()}};
  port.later = {Order::render(bucket(0))};
  port.started = &engine.started;
  run_worker(engine, {}, {}, port, 1, 0);
  EXPECT_TRUE(engine.hinted_during_render);
  EXPECT_EQ(engine.hinted, (std::vector<std::size_t>{1}));
  EXPECT_EQ(engine.rendered, (std::vector<int>{7, 0}));
}

TEST(WorkerLoop, ARevokedBucketIsNotRendered) {
  FakeEngine engine;
  FakePort port;
  port.rounds = {{Order::render(bucket(0)), Order::render(bucket(1)), Order::render(bucket(2)),
                  Order::revoke(1)},
                 {Order::stop()}};
  run_worker(engine, {}, {}, port, 1, 0);
  EXPECT_EQ(engine.rendered, (std::vector<int>{0, 2}));
}

// A revoke of the bucket in progress (another rank's copy came first) cancels it: nothing is
// sent for it, and the next one renders.
TEST(WorkerLoop, ARevokeOfTheBucketInProgressCancelsIt) {
  FakeEngine engine;
  FakePort port;
  port.rounds = {{Order::render(bucket(6)), Order::render(bucket(0))}, {Order::stop()}};
  port.later = {Order::revoke(6)};
  port.started = &engine.started;
  const auto start = std::chrono::steady_clock::now();
  run_worker(engine, {}, {}, port, 1, 0);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
  EXPECT_TRUE(engine.cancelled);
  EXPECT_EQ(engine.rendered, (std::vector<int>{6, 0}));
  ASSERT_EQ(port.sent.size(), 3u);  // hello, bucket 0, bye
  EXPECT_EQ(port.sent[1].kind, Message::Kind::Result);
  EXPECT_EQ(port.sent[1].bucket, 0);
  EXPECT_EQ(port.sent[2].kind, Message::Kind::Bye);
}

// A stop (the job is done: this was a copy that lost) cancels the bucket in progress too.
TEST(WorkerLoop, AStopCancelsTheBucketInProgress) {
  FakeEngine engine;
  FakePort port;
  port.rounds = {{Order::render(bucket(6)), Order::render(bucket(0))}};
  port.later = {Order::stop()};
  port.started = &engine.started;
  run_worker(engine, {}, {}, port, 1, 0);
  EXPECT_TRUE(engine.cancelled);
  EXPECT_EQ(engine.rendered, (std::vector<int>{6}));
  ASSERT_EQ(port.sent.size(), 2u);  // hello, bye
  EXPECT_EQ(port.sent[1].kind, Message::Kind::Bye);
}

TEST(WorkerLoop, FailuresAreMessagesAndTheLoopGoesOn) {
  FakeEngine engine;
  FakePort port;
  port.rounds = {{Order::render(bucket(3)), Order::render(bucket(4)), Order::render(bucket(5))},
                 {Order::stop()}};
  run_worker(engine, {}, {}, port, 1, 0);
  ASSERT_EQ(port.sent.size(), 5u);
  EXPECT_EQ(port.sent[1].kind, Message::Kind::Failed);
  EXPECT_EQ(port.sent[1].bucket, 3);
  EXPECT_FALSE(port.sent[1].fatal);
  EXPECT_EQ(port.sent[2].error, "bad scene");
  EXPECT_TRUE(port.sent[2].fatal);
  EXPECT_EQ(port.sent[3].kind, Message::Kind::Result);
}

TEST(WorkerLoop, AFailedPrepareSaysSoInItsHello) {
  FakeEngine engine;
  engine.fail_prepare = true;
  FakePort port;
  port.rounds = {{Order::stop()}};
  run_worker(engine, {}, {}, port, 1, 0);
  ASSERT_EQ(port.sent.size(), 2u);
  EXPECT_FALSE(port.sent[0].hello.ok);
  EXPECT_EQ(port.sent[0].hello.error, "scene.pov:1:1: bad");
}
