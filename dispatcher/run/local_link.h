// A worker inside the master's own process, on a thread of its own, running the same worker
// loop as an MPI rank: the same master renders a job without mpirun, or with a single rank.
#pragma once

#include "dispatcher/run/link.h"
#include "dispatcher/run/worker.h"

#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

namespace dispatcher {

class LocalLink : public Link {
public:
  LocalLink(Engine& engine, const EngineJob& job, const Resources& resources, double epoch,
            const Pacing& pacing);
  ~LocalLink() override;  // waits for the worker thread, which ends once stopped
  std::vector<int> workers() const override { return {0}; }
  void send(int rank, const Order& order) override;
  std::optional<Message> poll() override;

private:
  // A queue one thread fills and another drains, with a bounded wait.
  template <class T>
  struct Queue {
    std::mutex mutex;
    std::condition_variable ready;
    std::deque<T> items;
    void push(T item);
    std::optional<T> pop(bool wait, std::chrono::milliseconds bound);
  };
  class Port;
  Queue<Order> orders_;
  Queue<Message> messages_;
  std::thread worker_;
};

}  // namespace dispatcher
