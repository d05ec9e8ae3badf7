// The partitioner: a job and an engine's constraints -> the ordered list of buckets.
#pragma once

#include "dispatcher/run/job.h"

#include <vector>

namespace dispatcher {

struct Partition {
  std::vector<Bucket> buckets;  // ids are indices; frame-major, then row-major tiles
  int tile_size = 0;            // tile edge actually used (after snapping to the engine's grid)
  int samples_per_bucket = 0;   // samples per bucket actually used
};

// Throws Error when the engine cannot take the bucket kind (sample ranges it cannot offset).
Partition partition(const Job& job, const Capabilities& caps);

// Tiles, each cut into the sample ranges [0, k1), [k1, k2), ... that end at every count of
// `prefix_samples` (ascending, the last one the job's spp), ordered range by range: the film can
// keep the image of every prefix, which is the image of a render with that many samples.
// Throws Error when the engine cannot render sample ranges or the counts are not ascending.
Partition prefix_partition(const Job& job, const Capabilities& caps,
                           const std::vector<int>& prefix_samples);

}  // namespace dispatcher
