// The report's charts of where the time went: a timeline (one row per rank, one box per
// bucket) and the buckets each rank rendered (the paper's bar chart).
#pragma once

#include "dispatcher/core/labels.h"
#include "dispatcher/run/report.h"

#include <filesystem>

namespace dispatcher {

// One row per rank: its engine start-up (grey), then a box per bucket from its start to its
// end, coloured by frame (several frames) or by attempt (one frame: first attempts blue,
// later ones orange), results that came second red; a time axis below.
void write_timeline(const std::filesystem::path& path, const RunReport& report);

// A bar per rank (in the node map's colours): the buckets it rendered, the count above.
void write_bucket_bars(const std::filesystem::path& path, const RunReport& report);

// A display-referred RGB picture to draw charts on (dark background, white text).
struct Picture {
  Picture(int width, int height);
  void box(int x0, int y0, int x1, int y1, const float c[3]);  // filled, inclusive corners
  void line(int x0, int y0, int x1, int y1, const float c[3]);
  void text(int x, int y, const std::string& s, TextAlignX ax = TextAlignX::Left,
            TextAlignY ay = TextAlignY::Center, const float* colour = nullptr);
  void write(const std::filesystem::path& path) const;
  int w, h;
  std::vector<float> pixels;
};

// A round step (1, 2 or 5 times a power of ten) for about `ticks` ticks over `span`.
double nice_step(double span, int ticks);

// Writes a display-referred RGB image (the values are what the file shows).
void write_display_png(const std::filesystem::path& path, int w, int h, std::vector<float> img);

}  // namespace dispatcher
