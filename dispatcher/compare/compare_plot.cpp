#include "dispatcher/compare/compare_plot.h"

#include "adapters/engine.h"
#include "dispatcher/run/film.h"
#include "dispatcher/compare/pixel_font.h"
#include "dispatcher/run/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace dispatcher {
namespace fs = std::filesystem;

std::string fixed(double v, int digits) {
  if (std::isinf(v)) return "inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

namespace {

std::string engine_colour_css(size_t index) {
  float c[3];
  rank_colour(int(index) + 1, c);
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", int(c[0] * 255), int(c[1] * 255),
                int(c[2] * 255));
  return buf;
}

size_t engine_index(const CompareResult& r, const std::string& engine) {
  auto it = std::find(r.engines.begin(), r.engines.end(), engine);
  return size_t(it - r.engines.begin());
}

// Points of the time-against-error plot: rows with a non-zero error to their own reference.
struct PlotPoint {
  double seconds, rmse;
  size_t engine;
  bool pareto;
};

struct PlotFrame {
  std::vector<PlotPoint> points;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;  // log10 bounds
  bool empty() const { return points.empty(); }
};

PlotFrame plot_frame(const CompareResult& result) {
  PlotFrame f;
  for (auto& r : result.rows)
    if (r.ok && r.own && r.own->rmse > 0 && r.wall_seconds > 0)
      f.points.push_back({r.wall_seconds, r.own->rmse, engine_index(result, r.engine), r.pareto});
  if (f.points.empty()) return f;
  f.x0 = f.y0 = 1e300, f.x1 = f.y1 = -1e300;
  for (auto& p : f.points) {
    f.x0 = std::min(f.x0, std::log10(p.seconds)), f.x1 = std::max(f.x1, std::log10(p.seconds));
    f.y0 = std::min(f.y0, std::log10(p.rmse)), f.y1 = std::max(f.y1, std::log10(p.rmse));
  }
  // Whole decades around the data, at least one wide.
  f.x0 = std::floor(f.x0), f.x1 = std::max(std::ceil(f.x1), f.x0 + 1);
  f.y0 = std::floor(f.y0), f.y1 = std::max(std::ceil(f.y1), f.y0 + 1);
  return f;
}

std::vector<size_t> by_time(const std::vector<PlotPoint>& points, size_t engine) {
  std::vector<size_t> idx;
  for (size_t i = 0; i < points.size(); ++i)
    if (points[i].engine == engine) idx.push_back(i);
  std::sort(idx.begin(), idx.end(),
            [&](size_t a, size_t b) { return points[a].seconds < points[b].seconds; });
  return idx;
}

std::string decade_label(int e) {
  if (e >= 0) return fixed(std::pow(10.0, e), 0);
  return fixed(std::pow(10.0, e), -e);
}

}  // namespace

// The plot as inline SVG for the page.
std::string plot_svg(const CompareResult& result) {
  PlotFrame f = plot_frame(result);
  if (f.empty())
    return "<p>No run has a non-zero error against its own reference: nothing to plot.</p>";
  const double W = 760, H = 400, L = 70, R = 190, T = 20, B = 50;
  auto X = [&](double s) { return L + (std::log10(s) - f.x0) / (f.x1 - f.x0) * (W - L - R); };
  auto Y = [&](double e) { return T + (f.y1 - std::log10(e)) / (f.y1 - f.y0) * (H - T - B); };
  std::ostringstream svg;
  svg << "<svg id=\"plot\" width=\"" << W << "\" height=\"" << H
      << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
         "fill=\"white\"/>\n";
  for (int e = int(f.x0); e <= int(f.x1); ++e) {
    double x = X(std::pow(10.0, e));
    svg << "<line x1=\"" << x << "\" y1=\"" << T << "\" x2=\"" << x << "\" y2=\"" << H - B
        << "\" stroke=\"#ddd\"/><text x=\"" << x << "\" y=\"" << H - B + 16
        << "\" text-anchor=\"middle\">" << decade_label(e) << "</text>\n";
  }
  for (int e = int(f.y0); e <= int(f.y1); ++e) {
    double y = Y(std::pow(10.0, e));
    svg << "<line x1=\"" << L << "\" y1=\"" << y << "\" x2=\"" << W - R << "\" y2=\"" << y
        << "\" stroke=\"#ddd\"/><text x=\"" << L - 6 << "\" y=\"" << y + 4
        << "\" text-anchor=\"end\">" << decade_label(e) << "</text>\n";
  }
  double target_y = Y(result.target_rmse);
  if (target_y >= T && target_y <= H - B)
    svg << "<line x1=\"" << L << "\" y1=\"" << target_y << "\" x2=\"" << W - R << "\" y2=\""
        << target_y << "\" stroke=\"#999\" stroke-dasharray=\"4 3\"/><text x=\"" << W - R - 4
        << "\" y=\"" << target_y - 4 << "\" text-anchor=\"end\" fill=\"#666\">target</text>\n";
  svg << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << W - L - R << "\" height=\""
      << H - T - B << "\" fill=\"none\" stroke=\"black\"/>\n";
  svg << "<text x=\"" << (L + W - R) / 2 << "\" y=\"" << H - 12
      << "\" text-anchor=\"middle\">wall seconds (log)</text>\n<text x=\"16\" y=\""
      << (T + H - B) / 2 << "\" text-anchor=\"middle\" transform=\"rotate(-90 16 "
      << (T + H - B) / 2 << ")\">RMSE against own reference (log)</text>\n";
  for (size_t e = 0; e < result.engines.size(); ++e) {
    auto idx = by_time(f.points, e);
    if (idx.empty()) continue;
    std::string colour = engine_colour_css(e);
    svg << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\" points=\"";
    for (size_t i : idx) svg << X(f.points[i].seconds) << "," << Y(f.points[i].rmse) << " ";
    svg << "\"/>\n";
    for (size_t i : idx) {
      double x = X(f.points[i].seconds), y = Y(f.points[i].rmse);
      svg << "<circle cx=\"" << x << "\" cy=\"" << y << "\" r=\"4\" fill=\"" << colour << "\"/>\n";
      if (f.points[i].pareto)
        svg << "<circle cx=\"" << x << "\" cy=\"" << y
            << "\" r=\"8\" fill=\"none\" stroke=\"black\"/>\n";
    }
    svg << "<text x=\"" << W - R + 12 << "\" y=\"" << T + 16 + 16 * double(e) << "\" fill=\""
        << colour << "\">&#9632; " << result.engines[e] << "</text>\n";
  }
  svg << "<text x=\"" << W - R + 12 << "\" y=\"" << T + 16 + 16 * double(result.engines.size())
      << "\">&#9675; Pareto front</text>\n</svg>\n";
  return svg.str();
}

namespace {

void fill_rect(std::vector<float>& img, int w, int h, int x0, int y0, int x1, int y1,
               const float c[3]) {
  for (int y = std::max(0, y0); y < std::min(h, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(w, x1); ++x)
      for (int k = 0; k < 3; ++k) img[(size_t(y) * w + x) * 3 + k] = c[k];
}

void draw_line(std::vector<float>& img, int w, int h, double xa, double ya, double xb, double yb,
               const float c[3], int thick) {
  int n = int(std::max(std::abs(xb - xa), std::abs(yb - ya))) + 1;
  for (int i = 0; i <= n; ++i) {
    double t = double(i) / n;
    int x = int(std::lround(xa + (xb - xa) * t)), y = int(std::lround(ya + (yb - ya) * t));
    fill_rect(img, w, h, x - thick / 2, y - thick / 2, x - thick / 2 + thick, y - thick / 2 + thick,
              c);
  }
}

}  // namespace

// The same plot as a PNG, drawn pixel by pixel.
void write_plot_png(const CompareResult& result, const fs::path& path) {
  const int W = 760, H = 400, L = 70, R = 190, T = 20, B = 50;
  std::vector<float> img(size_t(W) * H * 3, 1.f);
  const float black[3] = {0, 0, 0}, grey[3] = {0.85f, 0.85f, 0.85f}, dark[3] = {0.4f, 0.4f, 0.4f};
  PlotFrame f = plot_frame(result);
  if (f.empty()) {
    draw_text(img, W, H, 20, 20, "NO RUN HAS A NON-ZERO ERROR: NOTHING TO PLOT", 2, black);
    write_image(path, W, H, 3, img, 8, Encoding::Display);
    return;
  }
  auto X = [&](double s) { return L + (std::log10(s) - f.x0) / (f.x1 - f.x0) * (W - L - R); };
  auto Y = [&](double e) { return T + (f.y1 - std::log10(e)) / (f.y1 - f.y0) * (H - T - B); };
  for (int e = int(f.x0); e <= int(f.x1); ++e) {
    double x = X(std::pow(10.0, e));
    draw_line(img, W, H, x, T, x, H - B, grey, 1);
    std::string label = decade_label(e);
    draw_text(img, W, H, int(x) - text_width(label, 2) / 2, H - B + 8, label, 2, black);
  }
  for (int e = int(f.y0); e <= int(f.y1); ++e) {
    double y = Y(std::pow(10.0, e));
    draw_line(img, W, H, L, y, W - R, y, grey, 1);
    std::string label = decade_label(e);
    draw_text(img, W, H, L - 6 - text_width(label, 2), int(y) - 5, label, 2, black);
  }
  double ty = Y(result.target_rmse);
  if (ty >= T && ty <= H - B)
    for (int x = L; x < W - R; x += 8) draw_line(img, W, H, x, ty, x + 4, ty, dark, 1);
  draw_line(img, W, H, L, T, W - R, T, black, 1);
  draw_line(img, W, H, L, H - B, W - R, H - B, black, 1);
  draw_line(img, W, H, L, T, L, H - B, black, 1);
  draw_line(img, W, H, W - R, T, W - R, H - B, black, 1);
  const std::string xlabel = "WALL SECONDS (LOG)";
  draw_text(img, W, H, (L + W - R - text_width(xlabel, 2)) / 2, H - 18, xlabel, 2, black);
  draw_text(img, W, H, 4, 4, "RMSE VS OWN REFERENCE (LOG)", 2, black);
  for (size_t e = 0; e < result.engines.size(); ++e) {
    auto idx = by_time(f.points, e);
    if (idx.empty()) continue;
    float c[3];
    rank_colour(int(e) + 1, c);
    for (size_t j = 1; j < idx.size(); ++j)
      draw_line(img, W, H, X(f.points[idx[j - 1]].seconds), Y(f.points[idx[j - 1]].rmse),
                X(f.points[idx[j]].seconds), Y(f.points[idx[j]].rmse), c, 2);
    for (size_t i : idx) {
      int x = int(X(f.points[i].seconds)), y = int(Y(f.points[i].rmse));
      if (f.points[i].pareto) {  // a black ring: a hollow square around the point
        fill_rect(img, W, H, x - 8, y - 8, x + 9, y + 9, black);
        const float white[3] = {1, 1, 1};
        fill_rect(img, W, H, x - 6, y - 6, x + 7, y + 7, white);
      }
      fill_rect(img, W, H, x - 4, y - 4, x + 5, y + 5, c);
    }
    int ly = T + 10 + 16 * int(e);
    fill_rect(img, W, H, W - R + 12, ly, W - R + 22, ly + 10, c);
    draw_text(img, W, H, W - R + 28, ly, result.engines[e], 2, black);
  }
  int ly = T + 10 + 16 * int(result.engines.size());
  fill_rect(img, W, H, W - R + 12, ly, W - R + 22, ly + 10, black);
  draw_text(img, W, H, W - R + 28, ly, "PARETO (RINGED)", 2, black);
  write_image(path, W, H, 3, img, 8, Encoding::Display);
}

// Every run's image above its heat map, all at one integer scale, labelled.
void write_sheet_png(const CompareResult& result, const fs::path& dir, const fs::path& path) {
  std::vector<const CompareRow*> rows;
  for (auto& r : result.rows)
    if (r.ok) rows.push_back(&r);
  const int zoom = std::max(1, 160 / std::max(1, result.width));
  const int iw = result.width * zoom, ih = result.height * zoom, pad = 10, line = 14;
  const int cols = int(std::min<size_t>(std::max<size_t>(rows.size(), 1), 6));
  const int cell_w = std::max(iw, 4 * 2 * 20) + pad, cell_h = 2 * ih + 2 + 3 * line + 2 * pad;
  const int W = cols * cell_w + pad;
  const int H = std::max(1, int((rows.size() + cols - 1) / cols) * cell_h + pad);
  std::vector<float> img(size_t(W) * H * 3, 0.15f);
  const float white[3] = {1, 1, 1};
  for (size_t i = 0; i < rows.size(); ++i) {
    int x0 = pad + int(i % cols) * cell_w, y0 = pad + int(i / cols) * cell_h;
    auto blit = [&](const fs::path& file, int top) {
      DisplayImage part = read_display_image(file);
      for (int y = 0; y < ih; ++y)
        for (int x = 0; x < iw; ++x) {
          int sx = std::min(x / zoom, part.width - 1), sy = std::min(y / zoom, part.height - 1);
          for (int k = 0; k < 3; ++k)
            img[(size_t(top + y) * W + x0 + x) * 3 + k] =
                part.rgb[(size_t(sy) * part.width + sx) * 3 + k];
        }
    };
    blit(dir / rows[i]->image, y0);
    if (!rows[i]->heat_map.empty()) blit(dir / rows[i]->heat_map, y0 + ih + 2);
    std::string error = rows[i]->own ? "RMSE " + fixed(rows[i]->own->rmse * 255, 2) + "/255" : "";
    if (rows[i]->own_reference) error = "OWN REFERENCE";
    const size_t fits = size_t(cell_w - pad) / 8;
    int ty = y0 + 2 * ih + 2 + 6;
    draw_text(img, W, H, x0, ty, rows[i]->engine.substr(0, fits), 2, white);
    draw_text(img, W, H, x0, ty + line, rows[i]->settings.substr(0, fits), 2, white);
    draw_text(img, W, H, x0, ty + 2 * line, error.substr(0, fits), 2, white);
  }
  write_image(path, W, H, 3, img, 8, Encoding::Display);
}

}  // namespace dispatcher
