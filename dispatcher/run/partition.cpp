#include "dispatcher/run/partition.h"

namespace dispatcher {

namespace {

// Appends the tiles of one frame, each over samples [begin, end), row-major.
void add_tiles(Partition& p, const Job& job, int frame, int size, int begin, int end) {
  for (int y = 0; y < job.height; y += size)
    for (int x = 0; x < job.width; x += size) {
      Bucket b;
      b.id = int(p.buckets.size());
      b.frame = frame;
      b.rect = {x, y, std::min(x + size, job.width), std::min(y + size, job.height)};
      b.sample_begin = begin;
      b.sample_end = end;
      p.buckets.push_back(b);
    }
}

}  // namespace

Partition partition(const Job& job, const Capabilities& caps) {
  Partition p;
  int size = job.effective_bucket_size();
  if (job.bucket == BucketKind::Samples) {
    if (!caps.sample_ranges)
      throw Error("key 'bucket': engine '" + job.engine +
                  "' cannot render sample ranges (it cannot offset its samples); use tiles or frames");
    p.samples_per_bucket = std::min(size, job.spp);
    p.tile_size = std::max(job.width, job.height);
    for (int frame : job.frames)
      for (int s = 0; s < job.spp; s += p.samples_per_bucket) {
        Bucket b;
        b.id = int(p.buckets.size());
        b.frame = frame;
        b.rect = {0, 0, job.width, job.height};
        b.sample_begin = s;
        b.sample_end = std::min(s + p.samples_per_bucket, job.spp);
        p.buckets.push_back(b);
      }
    return p;
  }
  // Tiles (and frames, whose default size is the whole frame). Edges on the engine's grid.
  if (caps.block_grid > 0) size = (size + caps.block_grid - 1) / caps.block_grid * caps.block_grid;
  p.tile_size = size;
  p.samples_per_bucket = job.spp;
  for (int frame : job.frames) add_tiles(p, job, frame, size, 0, job.spp);
  return p;
}

Partition prefix_partition(const Job& job, const Capabilities& caps,
                           const std::vector<int>& prefix_samples) {
  if (!caps.sample_ranges)
    throw Error("engine '" + job.engine +
                "' cannot render sample ranges (it cannot offset its samples): no prefix sweep");
  for (size_t i = 0; i < prefix_samples.size(); ++i)
    if (prefix_samples[i] < 1 || (i > 0 && prefix_samples[i] <= prefix_samples[i - 1]))
      throw Error("internal: prefix sample counts must be positive and ascending");
  if (prefix_samples.empty() || prefix_samples.back() != job.spp)
    throw Error("internal: the last prefix must be the job's spp");
  Partition p;
  const int size = job.bucket == BucketKind::Tiles ? job.effective_bucket_size()
                                                   : std::max(job.width, job.height);
  p.tile_size = size;
  p.samples_per_bucket = prefix_samples.front();
  for (int frame : job.frames) {
    int begin = 0;
    for (int end : prefix_samples) {
      add_tiles(p, job, frame, size, begin, end);
      begin = end;
    }
  }
  return p;
}

}  // namespace dispatcher
