#include "dispatcher/run/live_view.h"

#include "dispatcher/run/film.h"
#include "dispatcher/run/report.h"

#include <algorithm>
#include <cmath>

namespace dispatcher {
using nlohmann::json;

const char* to_string(BucketState state) {
  switch (state) {
    case BucketState::Queued:
      return "queued";
    case BucketState::Held:
      return "held";
    case BucketState::Rendering:
      return "rendering";
    case BucketState::Done:
      return "done";
    case BucketState::Failed:
      return "failed";
    case BucketState::Retried:
      return "retried";
  }
  return "?";
}

LiveView::LiveView(const Job& job, const Partition& partition, int mpi_ranks, int preview_edge)
    : job_(job), buckets_(partition.buckets), mpi_ranks_(mpi_ranks) {
  const int edge = std::max(job.width, job.height);
  scale_ = std::max(1, (edge + preview_edge - 1) / std::max(1, preview_edge));
  preview_w_ = (job.width + scale_ - 1) / scale_;
  preview_h_ = (job.height + scale_ - 1) / scale_;
}

void LiveView::add_tile(const Tile& tile) { outgoing_.push_back(tile); }

bool LiveView::publish(LiveStatus status, double now, bool wait) {
  std::unique_lock lock(handover_, std::defer_lock);
  if (wait)
    lock.lock();
  else if (!lock.try_lock())
    return false;
  handed_status_ = std::make_shared<const LiveStatus>(std::move(status));
  if (handed_tiles_.empty())
    handed_tiles_.swap(outgoing_);
  else
    std::move(outgoing_.begin(), outgoing_.end(), std::back_inserter(handed_tiles_));
  outgoing_.clear();
  ++handed_sequence_;
  lock.unlock();
  published_at_ = now;
  return true;
}

void LiveView::take_handover() {
  std::vector<Tile> tiles;
  {
    std::lock_guard lock(handover_);
    if (handed_sequence_ == sequence_) return;
    sequence_ = handed_sequence_;
    status_ = handed_status_;
    tiles.swap(handed_tiles_);
  }
  for (const Tile& t : tiles) fold(t);
}

// A tile into its frame's preview: each of its pixels adds its mean weighted by its samples, so
// sample-range buckets show as their running mean, and a downscaled preview boxes its pixels.
void LiveView::fold(const Tile& t) {
  if (t.channels < 3 || t.pixels.size() < size_t(t.bucket.rect.area()) * t.channels) return;
  Preview& p = previews_[t.bucket.frame];
  if (p.weight.empty()) {
    p.sum.assign(size_t(preview_w_) * preview_h_ * 3, 0.f);
    p.weight.assign(size_t(preview_w_) * preview_h_, 0.f);
    // Keep the previews of the frames touched last: an animation does not grow without bound.
    if (previews_.size() > 8) {
      auto oldest = std::min_element(previews_.begin(), previews_.end(), [](auto& a, auto& b) {
        return a.second.touched < b.second.touched;
      });
      if (oldest->first != t.bucket.frame) previews_.erase(oldest);
    }
  }
  p.display_encoded = t.encoding == Encoding::Display;
  p.touched = ++touches_;
  p.png.clear();
  const Rect& r = t.bucket.rect;
  const float w = float(t.bucket.samples());
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x) {
      const float* v = &t.pixels[(size_t(y - r.y0) * r.width() + (x - r.x0)) * t.channels];
      const size_t q = size_t(y / scale_) * preview_w_ + x / scale_;
      for (int k = 0; k < 3; ++k) p.sum[q * 3 + k] += w * v[k];
      p.weight[q] += w;
    }
}

std::string LiveView::frame_png(int frame) {
  if (std::find(job_.frames.begin(), job_.frames.end(), frame) == job_.frames.end()) return {};
  std::lock_guard lock(readers_);
  take_handover();
  Preview& p = previews_[frame];
  if (!p.png.empty()) return p.png;
  std::vector<unsigned char> rgb(size_t(preview_w_) * preview_h_ * 3);
  for (size_t q = 0; q < size_t(preview_w_) * preview_h_; ++q) {
    const bool empty = p.weight.empty() || p.weight[q] <= 0;
    for (int k = 0; k < 3; ++k) {
      float v = 0.16f;  // nothing yet: a dark grey the grid is drawn over
      if (!empty) {
        v = p.sum[q * 3 + k] / p.weight[q];
        v = p.display_encoded ? std::clamp(v, 0.f, 1.f) : srgb_encode(v);
      }
      rgb[q * 3 + k] = static_cast<unsigned char>(std::lround(v * 255));
    }
  }
  p.png = png_bytes(preview_w_, preview_h_, rgb);
  return p.png;
}

std::string LiveView::status_json() {
  std::lock_guard lock(readers_);
  take_handover();
  if (json_sequence_ != sequence_) {
    json_ = describe(status_ ? *status_ : LiveStatus{}).dump();
    json_sequence_ = sequence_;
  }
  return json_;
}

// Progress and ETA come from the buckets rendered in this run (not those from a journal): the
// frame-by-frame ETA counts the unfinished buckets up to that frame's last one, in the order
// they are handed out.
json LiveView::describe(const LiveStatus& s) const {
  const int total = int(buckets_.size());
  auto finished = [](BucketState st) {
    return st == BucketState::Done || st == BucketState::Retried;
  };
  int done = 0, rendered = 0;
  for (BucketState st : s.states) done += finished(st);
  for (const LiveRank& r : s.workers) rendered += r.buckets;
  const double rendering = s.rendering_since >= 0 ? s.elapsed - s.rendering_since : 0;
  const double rate = rendered > 0 && rendering > 0 ? rendered / rendering : 0;  // buckets/s
  auto eta = [&](int remaining) -> json {
    if (remaining == 0) return 0.0;
    if (rate <= 0) return nullptr;
    return remaining / rate;
  };

  json buckets = json::array();
  std::map<int, json> frames;
  int remaining = 0;
  for (int f : job_.frames)
    frames[f] = {{"frame", f}, {"buckets", 0}, {"done", 0}, {"eta_seconds", nullptr}};
  for (int i = 0; i < total && i < int(s.states.size()); ++i) {
    const Bucket& b = buckets_[i];
    buckets.push_back({{"id", b.id},
                       {"frame", b.frame},
                       {"rect", {b.rect.x0, b.rect.y0, b.rect.x1, b.rect.y1}},
                       {"samples", {b.sample_begin, b.sample_end}},
                       {"state", to_string(s.states[i])},
                       {"rank", s.ranks[i]},
                       {"attempts", s.attempts[i]}});
    json& f = frames[b.frame];
    f["buckets"] = f["buckets"].get<int>() + 1;
    if (finished(s.states[i]))
      f["done"] = f["done"].get<int>() + 1;
    else
      ++remaining;
    f["eta_seconds"] = eta(remaining);
  }
  json frame_rows = json::array();
  for (auto& [n, f] : frames) {
    f["written"] = f["buckets"] == f["done"] && f["buckets"].get<int>() > 0;
    frame_rows.push_back(f);
  }

  json ranks = json::array();
  for (const LiveRank& r : s.workers) {
    const double up = s.elapsed - r.ready_seconds;
    std::string state = r.left.empty() ? (r.host.empty()   ? "starting"
                                          : r.current >= 0 ? "rendering"
                                                           : "idle")
                                       : r.left;
    ranks.push_back(
        {{"rank", r.rank},
         {"host", r.host},
         {"state", state},
         {"reason", r.reason},
         {"colour", rank_colour_hex(r.rank)},
         {"buckets", r.buckets},
         {"rate", !r.host.empty() && up > 0 ? r.buckets / up : 0.0},
         {"busy_share", !r.host.empty() && up > 0 ? std::min(1.0, r.busy_seconds / up) : 0.0},
         {"current", r.current >= 0 ? json(r.current) : json(nullptr)},
         {"held", r.held},
         {"failures", r.failures}});
  }
  int failures = 0;
  for (const LiveRank& r : s.workers) failures += r.failures;
  return {{"job",
           {{"scene", job_.scene.string()},
            {"engine", job_.engine},
            {"output", job_.output.string()},
            {"width", job_.width},
            {"height", job_.height},
            {"frames", job_.frames},
            {"bucket", to_string(job_.bucket)},
            {"spp", job_.spp},
            {"mpi_ranks", mpi_ranks_}}},
          {"sequence", sequence_},
          {"phase", s.phase},
          {"error", s.error},
          {"elapsed_seconds", s.elapsed},
          {"eta_seconds", s.phase == "done" ? json(0.0) : eta(total - done)},
          {"progress",
           {{"buckets", total},
            {"done", done},
            {"rendered", rendered},
            {"resumed", s.resumed},
            {"failures", failures},
            {"percent", total ? 100.0 * done / total : 100.0},
            {"buckets_per_second", rate}}},
          {"preview", {{"width", preview_w_}, {"height", preview_h_}, {"scale", scale_}}},
          {"outputs", s.outputs},
          {"frames", frame_rows},
          {"ranks", ranks},
          {"buckets", buckets}};
}

}  // namespace dispatcher
