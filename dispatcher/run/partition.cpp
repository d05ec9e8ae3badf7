#include "dispatcher/run/partition.h"

#include <algorithm>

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
      throw Error(
          "key 'bucket': engine '" + job.engine +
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
  p.block_grid = caps.block_grid;
  p.starts_queued = caps.starts_queued;
  for (int frame : job.frames) add_tiles(p, job, frame, size, 0, job.spp);
  return p;
}

std::vector<Bucket> split_bucket(const Bucket& b, int grid, int first_id, int min_edge) {
  const int step = std::max(1, grid), least = std::max(min_edge, step);
  // Where an edge of `length` pixels from `origin` is cut: its middle on the grid, or nowhere.
  auto cut = [&](int origin, int length) {
    if (length < 2 * least) return -1;
    const int mid = (origin + length / 2 + step - 1) / step * step;
    return mid - origin >= least && origin + length - mid >= least ? mid : -1;
  };
  const Rect& r = b.rect;
  const int mx = cut(r.x0, r.width()), my = cut(r.y0, r.height());
  if (mx < 0 && my < 0) return {};
  std::vector<int> xs{r.x0}, ys{r.y0};
  if (mx >= 0) xs.push_back(mx);
  if (my >= 0) ys.push_back(my);
  xs.push_back(r.x1), ys.push_back(r.y1);
  std::vector<Bucket> parts;
  for (size_t j = 0; j + 1 < ys.size(); ++j)
    for (size_t i = 0; i + 1 < xs.size(); ++i) {
      Bucket p = b;
      p.id = first_id + int(parts.size());
      p.rect = {xs[i], ys[j], xs[i + 1], ys[j + 1]};
      parts.push_back(p);
    }
  return parts;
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
