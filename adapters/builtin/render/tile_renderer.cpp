#include "adapters/builtin/render/tile_renderer.h"

#include "dispatcher/core/parallel.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

namespace dispatcher::builtin {

namespace {

// Neumaier's compensated sum: the rounding error of every addition is kept in a second
// double, so a mean over millions of samples is as exact as the double it ends in.
struct CompensatedSum {
  double sum = 0, compensation = 0;
  void add(double x) {
    const double s = sum + x;
    compensation += std::abs(sum) >= std::abs(x) ? (sum - s) + x : (x - s) + sum;
    sum = s;
  }
  double value() const { return sum + compensation; }
};

}  // namespace

Tile render_tile(const Bucket& bucket, int threads, const SampleFunction& sample,
                 const std::atomic<bool>* cancel) {
  const auto start = std::chrono::steady_clock::now();
  Tile tile;
  tile.bucket = bucket;
  tile.channels = 3;
  const Rect& r = bucket.rect;
  const int width = std::max(0, r.width()), height = std::max(0, r.height());
  tile.pixels.assign(static_cast<std::size_t>(width) * height * 3, 0.0f);
  const int n = bucket.samples();
  const int workers = std::clamp(threads, 1, std::max(1, height));

  std::vector<long long> bad(workers, 0);  // per thread: summed after, in any order
  // Which thread renders a row does not matter: every sample is a function of its pixel.
  auto render_row = [&](long long row_index, int thread) {
    const int row = static_cast<int>(row_index);
    const int y = r.y0 + row;
    float* out = tile.pixels.data() + static_cast<std::size_t>(row) * width * 3;
    for (int x = r.x0; x < r.x1; ++x) {
      if (cancel && cancel->load(std::memory_order_relaxed)) return;
      CompensatedSum sum[3];
      for (int s = bucket.sample_begin; s < bucket.sample_end; ++s) {
        const Color c = sample(x, y, s);
        if (!c.is_finite()) {
          ++bad[thread];
          continue;
        }
        sum[0].add(c.r);
        sum[1].add(c.g);
        sum[2].add(c.b);
      }
      // Finite samples can still sum or average beyond double or float range: such a
      // pixel is written black and counted once, so nothing infinite reaches the film.
      bool overflow = false;
      for (int k = 0; k < 3; ++k) {
        const float v = static_cast<float>(sum[k].value() / n);
        overflow = overflow || !std::isfinite(v);
        *out++ = std::isfinite(v) ? v : 0.0f;
      }
      if (overflow) ++bad[thread];
    }
  };
  if (n > 0) parallel_for(height, workers, render_row);
  if (cancel && cancel->load()) throw Cancelled("builtin: bucket cancelled");
  for (long long b : bad) tile.bad_samples += b;
  tile.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return tile;
}

}  // namespace dispatcher::builtin
