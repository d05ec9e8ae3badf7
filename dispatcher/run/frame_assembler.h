// The master's frame assembly: a film per frame, made when the frame's first bucket arrives,
// written (to a temporary name, then renamed) when its last one is in, then dropped.
#pragma once

#include "dispatcher/run/film.h"
#include "dispatcher/run/job.h"
#include "dispatcher/run/partition.h"

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace dispatcher {

// What a caller may take from each finished frame's film before it is dropped.
struct FrameTap {
  std::vector<int> prefix_samples;  // the films keep the image at these sample counts
  std::function<void(int frame, const Film& film)> frame_done;
};

class FrameAssembler {
public:
  FrameAssembler(const Job& job, const Partition& partition, const FrameTap* tap);
  // Adds an accepted tile; writes its frame when complete and returns the path written, or an
  // empty string. Throws Error (a tile that does not fit, an image that cannot be written).
  std::string add(const Tile& tile);

private:
  const Job& job_;
  const FrameTap* tap_;
  std::map<int, std::vector<Bucket>> frame_buckets_;
  std::map<int, std::unique_ptr<Film>> films_;
};

}  // namespace dispatcher
