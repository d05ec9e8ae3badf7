// The unit of work and what comes back for it: plain data shared by the dispatcher and the
// engines.
#pragma once

#include <vector>

namespace dispatcher {

// Pixel rectangle, top-left origin, half-open: [x0, x1) x [y0, y1).
struct Rect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
  long long area() const { return static_cast<long long>(width()) * height(); }
  bool operator==(const Rect&) const = default;
};

// One unit of work: a frame, a pixel rectangle, a sample range.
struct Bucket {
  int id = 0;            // index in the partitioner's order; the film folds in this order
  int frame = 1;         // frame number (the scene's clock follows it)
  Rect rect;             // pixels
  int sample_begin = 0;  // sample range [sample_begin, sample_end) of every pixel
  int sample_end = 1;
  int samples() const { return sample_end - sample_begin; }
  bool operator==(const Bucket&) const = default;
};

// How a tile's values relate to the file: linear light (the film encodes it for PNG/TIFF), or
// already encoded by the engine for the output file (the film writes it as it is, which is how a
// merged frame can be bit-identical to the engine's own output).
enum class Encoding { Linear, Display };

// What an engine returns for a bucket: the mean of its samples per pixel, row-major over
// bucket.rect, plus counts for the report.
struct Tile {
  Bucket bucket;
  int channels = 3;
  Encoding encoding = Encoding::Linear;
  std::vector<float> pixels;  // rect.area() * channels
  double seconds = 0;         // wall time the engine spent on it
  double cpu_seconds = 0;     // the engine's CPU time for it (its thread, or its child process)
  long long bad_samples = 0;  // NaN/Inf samples dropped before they reached the film
};

}  // namespace dispatcher
