#include "dispatcher/run/local_link.h"

#include "dispatcher/run/worker.h"

#include <algorithm>

namespace dispatcher {

void LocalLink::send_revoke(int, int bucket_id) {
  std::erase_if(queue_, [bucket_id](const Bucket& b) { return b.id == bucket_id; });
}

std::optional<Message> LocalLink::poll() {
  if (!greeted_) {
    greeted_ = true;
    Message m(Message::Kind::Hello);
    m.hello = prepare_engine(engine_, job_);
    return m;
  }
  if (stopped_) {
    if (said_bye_) return std::nullopt;
    said_bye_ = true;
    Message m(Message::Kind::Bye);
    m.bye = {engine_.starts(), process_cpu_seconds()};
    return m;
  }
  if (queue_.empty()) return std::nullopt;
  Bucket b = queue_.front();
  queue_.pop_front();
  if (!queue_.empty()) engine_.upcoming({queue_.begin(), queue_.end()});
  return render_bucket(engine_, b, 0, epoch_);
}

}  // namespace dispatcher
