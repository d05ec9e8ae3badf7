#include "dispatcher/compare/compare_plot.h"

#include "adapters/engine.h"
#include "dispatcher/core/html.h"
#include "dispatcher/core/labels.h"
#include "dispatcher/run/film.h"
#include "dispatcher/run/report.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace dispatcher {
namespace fs = std::filesystem;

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

namespace IBA = OIIO::ImageBufAlgo;

// An RGB image drawn straight into `pixels` (display-referred, as write_image takes them).
OIIO::ImageBuf wrap(std::vector<float>& pixels, int w, int h) {
  return OIIO::ImageBuf(OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::FLOAT), pixels.data());
}

void check(bool ok, const OIIO::ImageBuf& img, const fs::path& path) {
  if (!ok) throw Error(path.string() + ": cannot draw the picture: " + img.geterror());
}

}  // namespace

// The same plot as a PNG.
void write_plot_png(const CompareResult& result, const fs::path& path, const fs::path& font) {
  const int W = 760, H = 400, L = 70, R = 190, T = 20, B = 50, size = 13;
  std::vector<float> pixels(size_t(W) * H * 3, 1.f);
  OIIO::ImageBuf img = wrap(pixels, W, H);
  const float black[3] = {0, 0, 0}, grey[3] = {0.85f, 0.85f, 0.85f}, dark[3] = {0.4f, 0.4f, 0.4f},
              white[3] = {1, 1, 1};
  auto line = [&](double xa, double ya, double xb, double yb, const float c[3]) {
    check(IBA::render_line(img, int(std::lround(xa)), int(std::lround(ya)), int(std::lround(xb)),
                           int(std::lround(yb)), {c, 3}),
          img, path);
  };
  auto box = [&](int x0, int y0, int x1, int y1, const float c[3], bool fill) {
    check(IBA::render_box(img, x0, y0, x1, y1, {c, 3}, fill), img, path);
  };
  PlotFrame f = plot_frame(result);
  if (f.empty()) {
    draw_label(pixels, W, 20, 20,
               "No run has a non-zero error against its own reference: nothing to plot.", size,
               black, font);
    write_image(path, W, H, 3, pixels, 8, Encoding::Display);
    return;
  }
  auto X = [&](double s) { return L + (std::log10(s) - f.x0) / (f.x1 - f.x0) * (W - L - R); };
  auto Y = [&](double e) { return T + (f.y1 - std::log10(e)) / (f.y1 - f.y0) * (H - T - B); };
  for (int e = int(f.x0); e <= int(f.x1); ++e) {
    const double x = X(std::pow(10.0, e));
    line(x, T, x, H - B, grey);
    draw_label(pixels, W, int(std::lround(x)), H - B + 6, decade_label(e), size, black, font,
               TextAlignX::Center);
  }
  for (int e = int(f.y0); e <= int(f.y1); ++e) {
    const double y = Y(std::pow(10.0, e));
    line(L, y, W - R, y, grey);
    draw_label(pixels, W, L - 6, int(std::lround(y)), decade_label(e), size, black, font,
               TextAlignX::Right, TextAlignY::Center);
  }
  const double ty = Y(result.target_rmse);
  if (ty >= T && ty <= H - B) {
    for (int x = L; x < W - R; x += 8) line(x, ty, x + 4, ty, dark);
    draw_label(pixels, W, W - R - 4, int(ty) - 3, "target", size, dark, font, TextAlignX::Right,
               TextAlignY::Bottom);
  }
  box(L, T, W - R, H - B, black, false);
  draw_label(pixels, W, (L + W - R) / 2, H - 6, "wall seconds (log)", size, black, font,
             TextAlignX::Center, TextAlignY::Bottom);
  {  // the y axis' title runs upwards beside it, as on the page
    const std::string title = "RMSE against own reference (log)";
    const int tw = label_width(title, size, font) + 4, th = size + 6;
    std::vector<float> strip(size_t(tw) * th * 3, 1.f);
    OIIO::ImageBuf across = wrap(strip, tw, th);
    draw_label(strip, tw, 2, 2, title, size, black, font);
    const OIIO::ImageBuf up = IBA::rotate270(across);
    check(IBA::paste(img, 8, (T + H - B - up.spec().height) / 2, 0, 0, up), img, path);
  }
  for (size_t e = 0; e < result.engines.size(); ++e) {
    auto idx = by_time(f.points, e);
    if (idx.empty()) continue;
    float c[3];
    rank_colour(int(e) + 1, c);
    for (size_t j = 1; j < idx.size(); ++j) {
      const double xa = X(f.points[idx[j - 1]].seconds), ya = Y(f.points[idx[j - 1]].rmse);
      const double xb = X(f.points[idx[j]].seconds), yb = Y(f.points[idx[j]].rmse);
      for (int d = 0; d < 4; ++d) line(xa + d % 2, ya + d / 2, xb + d % 2, yb + d / 2, c);  // 2 px
    }
    for (size_t i : idx) {
      const int x = int(X(f.points[i].seconds)), y = int(Y(f.points[i].rmse));
      if (f.points[i].pareto) {  // a black ring round the point
        box(x - 8, y - 8, x + 8, y + 8, black, true);
        box(x - 6, y - 6, x + 6, y + 6, white, true);
      }
      box(x - 4, y - 4, x + 4, y + 4, c, true);
    }
    const int ly = T + 10 + 18 * int(e);
    box(W - R + 12, ly, W - R + 22, ly + 10, c, true);
    draw_label(pixels, W, W - R + 28, ly + 5, result.engines[e], size, black, font,
               TextAlignX::Left, TextAlignY::Center);
  }
  const int ly = T + 10 + 18 * int(result.engines.size());
  box(W - R + 11, ly - 1, W - R + 23, ly + 11, black, false);
  box(W - R + 12, ly, W - R + 22, ly + 10, black, false);
  draw_label(pixels, W, W - R + 28, ly + 5, "Pareto front (ringed)", size, black, font,
             TextAlignX::Left, TextAlignY::Center);
  write_image(path, W, H, 3, pixels, 8, Encoding::Display);
}

// Every run's image above its heat map, all at one integer scale, labelled.
void write_sheet_png(const CompareResult& result, const fs::path& dir, const fs::path& path,
                     const fs::path& font) {
  std::vector<const CompareRow*> rows;
  for (auto& r : result.rows)
    if (r.ok) rows.push_back(&r);
  const int zoom = std::max(1, 160 / std::max(1, result.width));
  const int iw = result.width * zoom, ih = result.height * zoom, pad = 10, size = 12, line = 16;
  const int cols = int(std::min<size_t>(std::max<size_t>(rows.size(), 1), 6));
  const int cell_w = std::max(iw, 160) + pad, cell_h = 2 * ih + 2 + 3 * line + 2 * pad;
  const int W = cols * cell_w + pad;
  const int H = std::max(1, int((rows.size() + cols - 1) / cols) * cell_h + pad);
  std::vector<float> pixels(size_t(W) * H * 3, 0.15f);
  OIIO::ImageBuf sheet = wrap(pixels, W, H);
  const float white[3] = {1, 1, 1};
  // An image at the sheet's scale (pixels repeated: a box filter zoom wide), cut to its cell.
  auto place = [&](const fs::path& file, int x0, int y0) {
    DisplayImage part = read_display_image(file);
    OIIO::ImageBuf image = wrap(part.rgb, part.width, part.height);
    if (zoom > 1) {
      image = IBA::resize(image, "box", float(zoom),
                          OIIO::ROI(0, part.width * zoom, 0, part.height * zoom, 0, 1, 0, 3));
      check(!image.has_error(), image, file);
    }
    const OIIO::ROI cell(0, std::min(iw, image.spec().width), 0, std::min(ih, image.spec().height),
                         0, 1, 0, 3);
    check(IBA::paste(sheet, x0, y0, 0, 0, image, cell), sheet, path);
  };
  for (size_t i = 0; i < rows.size(); ++i) {
    const int x0 = pad + int(i % cols) * cell_w, y0 = pad + int(i / cols) * cell_h;
    place(dir / rows[i]->image, x0, y0);
    if (!rows[i]->heat_map.empty()) place(dir / rows[i]->heat_map, x0, y0 + ih + 2);
    std::string error = rows[i]->own ? "RMSE " + fixed(rows[i]->own->rmse * 255, 2) + "/255" : "";
    if (rows[i]->own_reference) error = "own reference";
    const int ty = y0 + 2 * ih + 2 + 4, fits = cell_w - pad;
    draw_label(pixels, W, x0, ty, fit_label(rows[i]->engine, fits, size, font), size, white, font);
    draw_label(pixels, W, x0, ty + line, fit_label(rows[i]->settings, fits, size, font), size,
               white, font);
    draw_label(pixels, W, x0, ty + 2 * line, fit_label(error, fits, size, font), size, white, font);
  }
  write_image(path, W, H, 3, pixels, 8, Encoding::Display);
}

}  // namespace dispatcher
