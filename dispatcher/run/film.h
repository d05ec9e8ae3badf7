// The film of one frame: tiles are copied in, sample-range partial images are added weighted by
// their sample counts, always in bucket order, so the image never depends on which rank
// rendered what or when it came back.
#pragma once

#include "adapters/engine.h"

#include <filesystem>
#include <map>
#include <vector>

namespace dispatcher {

class Film {
public:
  // `buckets`: every bucket of this frame, in partition order. `keep_prefixes`: sample counts
  // at which the image is also kept (each a boundary of every rectangle's sample ranges).
  Film(int width, int height, int channels, const std::vector<Bucket>& buckets,
       const std::vector<int>& keep_prefixes = {});

  // Takes one bucket's tile. Tiles of one rectangle are folded in sample order; a tile that
  // comes before its predecessor waits here until that one arrives.
  void add(const Tile& tile);
  bool complete() const { return remaining_ == 0; }

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  Encoding encoding() const { return encoding_; }
  // Linear, row-major, top row first; valid once complete().
  std::vector<float> pixels() const;
  // The image of the first `samples` samples of every pixel (one of keep_prefixes), as
  // pixels() would have given after those samples alone. Throws Error for another count.
  const std::vector<float>& prefix_pixels(int samples) const;

private:
  struct Group {  // the buckets that share one rectangle, in sample order
    Rect rect;
    std::vector<int> order;       // bucket ids sorted by sample_begin
    size_t next = 0;              // next position of `order` to fold
    std::map<int, Tile> waiting;  // arrived early
    int folded_samples = 0;       // samples per pixel folded so far
  };
  void fold(const Tile& t, Group& g);

  int width_, height_, channels_;
  Encoding encoding_ = Encoding::Linear;
  std::vector<double> sum_;        // sample-weighted sums
  std::vector<long long> weight_;  // samples per pixel folded
  std::vector<Group> groups_;
  std::map<int, size_t> group_of_;              // bucket id -> group
  std::map<int, std::vector<float>> prefixes_;  // sample count -> image
  int remaining_;
};

// Writes RGB(A) pixels: EXR as 32-bit float, PNG/TIFF at `bit_depth`, sRGB-encoded unless the
// pixels are already encoded for the file (Encoding::Display), or through `display` (linear
// pixels: the scene's colour management, see display.h) when it is given.
// An RGB PNG without colour management is written here with libpng; every other image through
// the OpenImageIO module (core/oiio_module.h), which rank 0 then loads. Both write the same
// values. Written to a temporary file beside `path` and renamed, so a failure never leaves a
// broken file nor destroys an earlier one. Throws Error.
void write_image(const std::filesystem::path& path, int width, int height, int channels,
                 const std::vector<float>& pixels, int bit_depth,
                 Encoding encoding = Encoding::Linear, const DisplayTransform* display = nullptr);
// Whether write_image writes such an image without the OpenImageIO module.
bool writes_without_oiio(const std::filesystem::path& path, int channels, Encoding encoding,
                         const DisplayTransform* display);
// The module's writer, for the images write_image leaves to it.
extern "C" void dispatcher_write_image_with_oiio(const std::filesystem::path& path, int width,
                                                 int height, int channels,
                                                 const std::vector<float>& pixels, int bit_depth,
                                                 Encoding encoding,
                                                 const DisplayTransform* display);

// An 8-bit RGB image (row-major, top row first) as PNG bytes, in memory: for pages. Throws Error.
std::string png_bytes(int width, int height, const std::vector<unsigned char>& rgb);

// sRGB transfer function of a linear value, clamped to [0, 1].
float srgb_encode(float linear);

}  // namespace dispatcher
