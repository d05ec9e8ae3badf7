// The partitioner: a job and an engine's constraints -> the ordered list of buckets.
#pragma once

#include "dispatcher/job.h"

#include <vector>

namespace dispatcher {

struct Partition {
  std::vector<Bucket> buckets;  // ids are indices; frame-major, then row-major tiles
  int tile_size = 0;            // tile edge actually used (after snapping to the engine's grid)
  int samples_per_bucket = 0;   // samples per bucket actually used
};

// Throws Error when the engine cannot take the bucket kind (sample ranges it cannot offset).
Partition partition(const Job& job, const Capabilities& caps);

}  // namespace dispatcher
