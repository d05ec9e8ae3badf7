// What a page watching a render sees (--serve): the master publishes a snapshot of its state at
// most a few times a second, and hands over the tiles it accepted since the last one; the
// server's threads read them. The master never waits for a reader: if one holds the hand-over
// lock, the master tries again on its next turn, and keeps its tiles until then.
#pragma once

#include "dispatcher/run/job.h"
#include "dispatcher/run/partition.h"

#include <nlohmann/json.hpp>

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace dispatcher {

enum class BucketState : char { Queued, Held, Rendering, Done, Failed, Retried };
const char* to_string(BucketState state);

struct LiveRank {
  int rank = 0;
  std::string host;          // empty: no hello yet (its engine is being prepared)
  double ready_seconds = 0;  // from the job's start to its hello
  int buckets = 0;           // finished
  double busy_seconds = 0;   // engine time of those
  int current = -1;          // the bucket it renders now (the first it holds), or -1
  int held = 0;              // buckets it holds, the current one included
  int failures = 0;          // buckets that failed on it
  std::string left;          // "", "blocklisted" or "lost"
  std::string reason;        // why it left
};

// The master's state at one moment.
struct LiveStatus {
  std::string phase = "starting";   // starting, rendering, done, failed
  std::string error;                // failed: why
  double elapsed = 0;               // seconds since the job's start
  double rendering_since = -1;      // elapsed when the first buckets were handed out
  int resumed = 0;                  // buckets taken from an earlier run's journal
  std::vector<BucketState> states;  // by bucket
  std::vector<int> ranks;           // by bucket: the rank that holds or rendered it (-1: none)
  std::vector<int> attempts;        // by bucket
  std::vector<LiveRank> workers;
  std::vector<std::string> outputs;  // images written so far
};

class LiveView {
public:
  // Previews are at most `preview_edge` pixels on their longer side (larger frames are boxed
  // down), so a 4K frame costs the page no more than a small one.
  LiveView(const Job& job, const Partition& partition, int mpi_ranks, int preview_edge = 960);

  // The master's side. A copy of an accepted tile, handed over with the next snapshot.
  void add_tile(const Tile& tile);
  // True when a snapshot is due (the last one went out at least `interval` seconds ago).
  bool due(double now) const { return now - published_at_ >= kInterval; }
  // Hands the snapshot and the tiles over unless a reader holds the lock (`wait`: the last
  // one, which waits). Returns whether it went out.
  bool publish(LiveStatus status, double now, bool wait = false);

  // The readers' side (any thread). /status as JSON: the job, progress and ETA, frame by frame,
  // one row per rank, every bucket's state.
  std::string status_json();
  // The preview of `frame` as a PNG (grey where nothing has arrived yet); empty when the job
  // has no such frame.
  std::string frame_png(int frame);

  static constexpr double kInterval = 0.25;

private:
  struct Preview {
    std::vector<float> sum;     // preview pixels x 3: sample-weighted sums
    std::vector<float> weight;  // samples folded per preview pixel
    bool display_encoded = false;
    std::string png;  // cached encoding, empty when stale
    long long touched = 0;
  };
  void take_handover();  // the readers' lock held
  void fold(const Tile& tile);
  nlohmann::json describe(const LiveStatus& s) const;

  const Job job_;
  const std::vector<Bucket> buckets_;
  const int mpi_ranks_;
  int scale_, preview_w_, preview_h_;

  // The master's own, never locked.
  std::vector<Tile> outgoing_;
  double published_at_ = -1e9;

  // Handed over: the master holds this lock only to move a snapshot and its tiles in.
  std::mutex handover_;
  std::shared_ptr<const LiveStatus> handed_status_;
  std::vector<Tile> handed_tiles_;
  long long handed_sequence_ = 0;

  // The readers' state.
  std::mutex readers_;
  std::shared_ptr<const LiveStatus> status_;
  long long sequence_ = -1, json_sequence_ = -2, touches_ = 0;
  std::string json_;
  std::map<int, Preview> previews_;
};

}  // namespace dispatcher
