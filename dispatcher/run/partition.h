// The partitioner: a job and an engine's constraints -> the ordered list of buckets.
#pragma once

#include "dispatcher/run/job.h"

#include <vector>

namespace dispatcher {

struct Partition {
  std::vector<Bucket> buckets;  // ids are indices; frame-major, then row-major tiles
  int tile_size = 0;            // tile edge actually used (after snapping to the engine's grid)
  int samples_per_bucket = 0;   // samples per bucket actually used
  int block_grid = 0;           // the engine's grid that tile edges keep to (0: none)
  bool starts_queued = false;   // the engine begins queued buckets early (Capabilities)
};

// The parts a bucket is cut into at the tail (the split schedule): its rectangle halved in
// each direction that stays at least `min_edge` pixels (and on `grid`), the same frame and
// samples, ids from `first_id`. Empty when it cannot be cut.
std::vector<Bucket> split_bucket(const Bucket& b, int grid, int first_id, int min_edge = 8);

// Throws Error when the engine cannot take the bucket kind (sample ranges it cannot offset).
Partition partition(const Job& job, const Capabilities& caps);

// Tiles, each cut into the sample ranges [0, k1), [k1, k2), ... that end at every count of
// `prefix_samples` (ascending, the last one the job's spp), ordered range by range: the film can
// keep the image of every prefix, which is the image of a render with that many samples.
// Throws Error when the engine cannot render sample ranges or the counts are not ascending.
Partition prefix_partition(const Job& job, const Capabilities& caps,
                           const std::vector<int>& prefix_samples);

}  // namespace dispatcher
