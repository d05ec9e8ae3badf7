// Error of an image against a reference, on display-referred values: RGB in [0, 1] as they are
// written to 8-bit files (sRGB-encoded), so 1/255 is one step of an 8-bit PNG.
#pragma once

#include <filesystem>
#include <vector>

namespace dispatcher {

struct DisplayImage {
  int width = 0, height = 0;
  std::vector<float> rgb;  // row-major, top row first, 3 values per pixel
};

struct ImageMetrics {
  double rmse = 0;     // over every pixel and channel
  double psnr = 0;     // 20 log10(1 / rmse); infinite for identical images
  double rel_mse = 0;  // mean of (x - r)^2 / (r^2 + 0.01): errors in dark parts count more
  double worst = 0;    // largest difference of one channel
  int worst_x = 0, worst_y = 0;
  double over_1 = 0;  // fraction of pixels with a channel more than 1/255 off
  double over_4 = 0;  // ... more than 4/255 off
};

// Reads a PNG/TIFF (its stored values) or an EXR (sRGB-encoded here); RGB of RGBA. Throws Error.
DisplayImage read_display_image(const std::filesystem::path& path);

// Throws Error when the sizes differ. RMSE, PSNR and the worst pixel come from OpenImageIO's
// ImageBufAlgo::compare; the relative error and the fractions are counted here.
ImageMetrics compare_images(const DisplayImage& image, const DisplayImage& reference);

// Per pixel the largest channel difference, as a colour ramp (black, red, yellow, white) that
// saturates at `full_scale`; display-referred RGB.
std::vector<float> heat_map(const DisplayImage& image, const DisplayImage& reference,
                            float full_scale);

}  // namespace dispatcher
