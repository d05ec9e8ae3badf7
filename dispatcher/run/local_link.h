// A worker inside the master's process: the same master loop renders a job without mpirun,
// or with a single rank.
#pragma once

#include "dispatcher/run/link.h"

#include <deque>

namespace dispatcher {

class LocalLink : public Link {
public:
  LocalLink(Engine& engine, const EngineJob& job, double epoch)
      : engine_(engine), job_(job), epoch_(epoch) {}
  std::vector<int> workers() const override { return {0}; }
  void send_bucket(int, const Bucket& bucket) override { queue_.push_back(bucket); }
  void send_revoke(int, int bucket_id) override;
  void send_stop(int) override { stopped_ = true; }
  std::optional<Message> poll() override;

private:
  Engine& engine_;
  const EngineJob& job_;
  double epoch_;
  std::deque<Bucket> queue_;
  bool greeted_ = false, stopped_ = false, said_bye_ = false;
};

}  // namespace dispatcher
