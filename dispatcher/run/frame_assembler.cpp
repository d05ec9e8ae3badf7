#include "dispatcher/run/frame_assembler.h"

namespace dispatcher {

FrameAssembler::FrameAssembler(const Job& job, const Partition& partition, const FrameTap* tap)
    : job_(job), tap_(tap) {
  for (const auto& b : partition.buckets) frame_buckets_[b.frame].push_back(b);
}

std::string FrameAssembler::add(const Tile& tile) {
  const int f = tile.bucket.frame;
  auto& film = films_[f];
  if (!film)
    film = std::make_unique<Film>(job_.width, job_.height, tile.channels, frame_buckets_[f],
                                  tap_ ? tap_->prefix_samples : std::vector<int>{});
  film->add(tile);
  if (!film->complete()) return {};
  const auto path = job_.output_for_frame(f);
  write_image(path, job_.width, job_.height, film->channels(), film->pixels(), job_.bit_depth,
              film->encoding(), job_.display ? &*job_.display : nullptr);
  if (tap_ && tap_->frame_done) tap_->frame_done(f, *film);
  films_.erase(f);
  return path.string();
}

}  // namespace dispatcher
