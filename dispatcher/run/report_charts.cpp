#include "dispatcher/run/report_charts.h"

#include "dispatcher/core/labels.h"
#include "dispatcher/run/film.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

// Images of the report are display-referred already: undo write_image's sRGB encoding.
float linear(float srgb) {
  return srgb <= 0.04045f ? srgb / 12.92f : std::pow((srgb + 0.055f) / 1.055f, 2.4f);
}

std::vector<int> ranks_of(const RunReport& r) {
  std::set<int> ranks;
  for (auto& w : r.workers) ranks.insert(w.rank);
  for (auto& b : r.buckets)
    if (b.rank >= 0 && b.parts == 0) ranks.insert(b.rank);
  return {ranks.begin(), ranks.end()};
}

}  // namespace

Picture::Picture(int width, int height)
    : w(width), h(height), pixels(size_t(width) * height * 3, 0.08f) {}

void Picture::box(int x0, int y0, int x1, int y1, const float c[3]) {
  fill_box(pixels, w, x0, y0, x1, y1, c);
}

void Picture::line(int x0, int y0, int x1, int y1, const float c[3]) {
  // Bresenham's: every pixel the line passes nearest, both ends drawn.
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  for (int err = dx + dy;;) {
    if (x0 >= 0 && x0 < w && y0 >= 0 && y0 < h)
      std::copy_n(c, 3, &pixels[(size_t(y0) * w + x0) * 3]);
    if (x0 == x1 && y0 == y1) return;
    const int e2 = 2 * err;
    if (e2 >= dy) err += dy, x0 += sx;
    if (e2 <= dx) err += dx, y0 += sy;
  }
}

void Picture::text(int x, int y, const std::string& s, TextAlignX ax, TextAlignY ay,
                   const float* colour) {
  static const float white[3] = {1.f, 1.f, 1.f};
  draw_label(pixels, w, x, y, s, 12, colour ? colour : white, kLabelFont, ax, ay);
}

void Picture::write(const fs::path& path) const { write_display_png(path, w, h, pixels); }

double nice_step(double span, int ticks) {
  const double raw = span / std::max(1, ticks);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (raw <= m * p) return m * p;
  return 10 * p;
}

void write_display_png(const fs::path& path, int w, int h, std::vector<float> img) {
  for (auto& v : img) v = linear(v);
  write_image(path, w, h, 3, img, 8);
}

void write_timeline(const fs::path& path, const RunReport& r) {
  const std::vector<int> ranks = ranks_of(r);
  const int n = std::max<int>(1, int(ranks.size()));
  const int row = std::clamp(720 / n, 2, 22), left = row >= 12 ? 64 : 8, right = 16;
  const int plot_w = 960, top = 8, axis = 28, W = left + plot_w + right, H = top + n * row + axis;
  Picture c(W, H);
  std::map<int, int> row_of;
  for (int i = 0; i < int(ranks.size()); ++i) row_of[ranks[i]] = i;
  const double span = std::max(1e-9, r.wall_seconds);
  auto X = [&](double t) {
    return left + int(std::lround(std::clamp(t / span, 0.0, 1.0) * plot_w));
  };
  const bool by_frame = r.job.frames.size() > 1;
  std::map<int, int> frame_index;
  for (int f : r.job.frames) frame_index.emplace(f, int(frame_index.size()));
  const float grey[3] = {0.35f, 0.35f, 0.35f}, first[3] = {0.25f, 0.55f, 0.95f},
              again[3] = {0.98f, 0.6f, 0.15f}, dropped[3] = {0.85f, 0.2f, 0.2f};
  for (auto& w : r.workers)
    if (row_of.count(w.rank)) {
      const int y = top + row_of[w.rank] * row;
      c.box(left, y + 1, X(w.ready_seconds) - 1, y + row - 2, grey);
    }
  auto draw = [&](const BucketRecord& b, const float* colour) {
    if (!row_of.count(b.rank) || b.parts > 0) return;
    const int y = top + row_of[b.rank] * row;
    float fc[3];
    if (!colour) {
      if (by_frame)
        rank_colour(frame_index[b.bucket.frame] + 1, fc);
      else
        std::copy_n(b.attempts > 1 ? again : first, 3, fc);
      colour = fc;
    }
    // A gap of one pixel between neighbouring boxes, where there is room for it.
    const int x0 = X(b.start), x1 = std::max(x0, X(b.end) - 1);
    c.box(x0, y + 1, x1, y + row - 2, colour);
  };
  for (auto& b : r.buckets) draw(b, nullptr);
  for (auto& b : r.dropped) draw(b, dropped);
  if (left > 8)
    for (auto& [rank, i] : row_of)
      c.text(left - 6, top + i * row + row / 2, fmt::format("rank {}", rank), TextAlignX::Right);
  const float tick[3] = {0.7f, 0.7f, 0.7f};
  const double step = nice_step(span, 8);
  const int axis_y = top + n * row + 2;
  c.box(left, axis_y, left + plot_w, axis_y, tick);
  for (double t = 0; t <= span * 1.0001; t += step) {
    c.box(X(t), axis_y, X(t), axis_y + 4, tick);
    c.text(X(t), axis_y + 6, fmt::format("{:g} s", t), TextAlignX::Center, TextAlignY::Top);
  }
  c.write(path);
}

void write_bucket_bars(const fs::path& path, const RunReport& r) {
  const std::vector<int> ranks = ranks_of(r);
  std::map<int, int> count;
  for (auto& b : r.buckets)
    if (b.rank >= 0 && b.parts == 0) count[b.rank]++;
  int most = 1;
  for (auto& [rank, k] : count) most = std::max(most, k);
  const int n = std::max<int>(1, int(ranks.size()));
  const int bar = std::clamp(900 / n, 2, 48), gap = bar >= 8 ? bar / 4 : 0;
  const bool labels = bar >= 24;
  const int plot_h = 240, top = 22, bottom = labels ? 22 : 6;
  const int W = std::max(240, 16 + n * (bar + gap)), H = top + plot_h + bottom;
  Picture c(W, H);
  for (int i = 0; i < n && i < int(ranks.size()); ++i) {
    const int rank = ranks[i], k = count.count(rank) ? count[rank] : 0;
    const int x0 = 8 + i * (bar + gap), h = int(std::lround(double(k) / most * plot_h));
    float colour[3];
    rank_colour(rank, colour);
    c.box(x0, top + plot_h - h, x0 + bar - 1, top + plot_h - 1, colour);
    if (!labels) continue;
    c.text(x0 + bar / 2, top + plot_h - h - 3, std::to_string(k), TextAlignX::Center,
           TextAlignY::Bottom);
    c.text(x0 + bar / 2, top + plot_h + 4, std::to_string(rank), TextAlignX::Center,
           TextAlignY::Top);
  }
  if (!labels) c.text(4, 10, fmt::format("buckets per rank (most: {})", most));
  c.write(path);
}

}  // namespace dispatcher
