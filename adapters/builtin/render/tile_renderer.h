// Renders a bucket: for each pixel of its rectangle, the mean of its samples
// [sample_begin, sample_end), accumulated in sample order in a compensated double sum. Rows are
// shared out among threads; since every sample is a pure function of (pixel, sample index), neither
// the thread count nor the tiling changes a single bit of the result.
#pragma once

#include "adapters/builtin/geometry/vecmath.h"
#include "adapters/engine.h"

#include <atomic>
#include <functional>

namespace dispatcher::builtin {

// Radiance of sample `sample` of pixel (x, y); called concurrently from several threads.
using SampleFunction = std::function<Color(int x, int y, int sample)>;

// NaN or infinite samples (any component) are dropped: they add 0 to the mean and are
// counted in Tile::bad_samples. A pixel whose finite samples average beyond float range is
// written as 0 and counted there once too.
// `cancel` (optional): once it reads true the remaining pixels are skipped and Cancelled thrown.
Tile render_tile(const Bucket& bucket, int threads, const SampleFunction& sample,
                 const std::atomic<bool>* cancel = nullptr);

}  // namespace dispatcher::builtin
