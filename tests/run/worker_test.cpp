// The worker loop through a fake port and a fake engine.
#include "dispatcher/run/worker.h"

#include <gtest/gtest.h>

#include <deque>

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
    if (b.id == 3) throw Error("crashed");
    if (b.id == 4) throw FatalError("bad scene");
    Tile t;
    t.pixels.assign(size_t(b.rect.area()) * 3, float(b.id));
    return t;
  }
  void upcoming(const std::vector<Bucket>& next) override { hinted.push_back(next.size()); }
  bool fail_prepare = false, got_resource = false;
  std::vector<int> rendered;
  std::vector<std::size_t> hinted;
};

// Orders given in rounds: each receive(wait=true) starts the next round.
class FakePort : public WorkerPort {
public:
  std::deque<std::vector<Order>> rounds;
  std::deque<Order> now;
  std::vector<Message> sent;
  std::optional<Order> receive(bool wait) override {
    if (now.empty() && wait && !rounds.empty()) {
      now.assign(rounds.front().begin(), rounds.front().end());
      rounds.pop_front();
    }
    if (now.empty()) {
      if (wait) return Order::stop();  // the test ran out of orders
      return std::nullopt;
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

TEST(WorkerLoop, ARevokedBucketIsNotRendered) {
  FakeEngine engine;
  FakePort port;
  port.rounds = {{Order::render(bucket(0)), Order::render(bucket(1)), Order::render(bucket(2)),
                  Order::revoke(1)},
                 {Order::stop()}};
  run_worker(engine, {}, {}, port, 1, 0);
  EXPECT_EQ(engine.rendered, (std::vector<int>{0, 2}));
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
