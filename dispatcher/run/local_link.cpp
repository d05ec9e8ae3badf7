#include "dispatcher/run/local_link.h"

#include "dispatcher/run/worker.h"

namespace dispatcher {

template <class T>
void LocalLink::Queue<T>::push(T item) {
  {
    std::lock_guard lock(mutex);
    items.push_back(std::move(item));
  }
  ready.notify_one();
}

template <class T>
std::optional<T> LocalLink::Queue<T>::pop(bool wait, std::chrono::milliseconds bound) {
  std::unique_lock lock(mutex);
  if (wait) ready.wait_for(lock, bound, [&] { return !items.empty(); });
  if (items.empty()) return std::nullopt;
  T item = std::move(items.front());
  items.pop_front();
  return item;
}

class LocalLink::Port : public WorkerPort {
public:
  explicit Port(LocalLink& link) : link_(link) {}
  std::optional<Order> receive(bool wait) override {
    for (;;) {  // the worker waits for as long as it takes; the bound only avoids lost wake-ups
      auto o = link_.orders_.pop(wait, std::chrono::milliseconds(50));
      if (o || !wait) return o;
    }
  }
  void send(const Message& m) override { link_.messages_.push(m); }

private:
  LocalLink& link_;
};

LocalLink::LocalLink(Engine& engine, const EngineJob& job, const Resources& resources, double epoch,
                     const Pacing& pacing) {
  worker_ = std::thread([this, &engine, job, resources, epoch, pacing] {
    Port port(*this);
    run_worker(engine, job, resources, port, 0, epoch, pacing);
  });
}

LocalLink::~LocalLink() {
  if (!worker_.joinable()) return;
  orders_.push(Order::stop());  // harmless when the master already stopped it
  worker_.join();
}

void LocalLink::send(int, const Order& order) { orders_.push(order); }

std::optional<Message> LocalLink::poll() {
  return messages_.pop(true, std::chrono::milliseconds(2));
}

}  // namespace dispatcher
