#include "dispatcher/compare_report.h"

#include "adapters/engine.h"
#include "dispatcher/film.h"
#include "dispatcher/pixel_font.h"
#include "dispatcher/report.h"

#include <OpenImageIO/strutil.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <unistd.h>

namespace dispatcher {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string fixed(double v, int digits) {
  if (std::isinf(v)) return "inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string general(double v) {
  if (std::isinf(v)) return "inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

void write_text(const fs::path& path, const std::string& text) {
  fs::path tmp = path;
  tmp += ".partial-" + std::to_string(getpid());
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) throw Error(path.string() + ": cannot write the file");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec)
    throw Error(path.string() + ": cannot move the finished file into place: " + ec.message());
}

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot read it back for the page");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
}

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
        << colour << "\">&#9632; " << html_escape(result.engines[e]) << "</text>\n";
  }
  svg << "<text x=\"" << W - R + 12 << "\" y=\"" << T + 16 + 16 * double(result.engines.size())
      << "\">&#9675; Pareto front</text>\n</svg>\n";
  return svg.str();
}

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

json metrics_json(const std::optional<ImageMetrics>& m) {
  if (!m) return nullptr;
  return {{"rmse", m->rmse},
          {"psnr", std::isinf(m->psnr) ? json(nullptr) : json(m->psnr)},
          {"rel_mse", m->rel_mse},
          {"worst", m->worst},
          {"worst_pixel", {m->worst_x, m->worst_y}},
          {"over_1_255", m->over_1},
          {"over_4_255", m->over_4}};
}

std::string data_uri(const fs::path& png) {
  return "data:image/png;base64," + OIIO::Strutil::base64_encode(slurp(png));
}

std::string metric_cells(const std::optional<ImageMetrics>& m) {
  if (!m) return "<td></td><td></td><td></td><td></td><td></td><td></td>";
  return "<td>" + fixed(m->rmse * 255, 3) + "</td><td>" + general(m->psnr) + "</td><td>" +
         general(m->rel_mse) + "</td><td>" + fixed(m->worst * 255, 1) + " at (" +
         std::to_string(m->worst_x) + "," + std::to_string(m->worst_y) + ")</td><td>" +
         fixed(100 * m->over_1, 2) + "</td><td>" + fixed(100 * m->over_4, 2) + "</td>";
}

const char* kPageCheck = R"JS(
<script>
// Checks that every image loaded and no script failed; the result is the #page-check element.
var pageErrors = [];
window.onerror = function (message) { pageErrors.push(String(message)); };
window.addEventListener('load', function () {
  var images = document.getElementsByTagName('img'), loaded = 0;
  for (var i = 0; i < images.length; ++i)
    if (images[i].complete && images[i].naturalWidth > 0) ++loaded;
    else pageErrors.push('image ' + (images[i].alt || i) + ' did not load');
  var check = document.getElementById('page-check');
  check.setAttribute('data-images', images.length);
  check.setAttribute('data-loaded', loaded);
  check.setAttribute('data-errors', pageErrors.length);
  check.textContent = 'images loaded: ' + loaded + ' of ' + images.length + '; errors: ' +
      (pageErrors.length ? pageErrors.join('; ') : 'none');
});
</script>
)JS";

std::string page(const CompareResult& result, const fs::path& dir) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>compare: "
    << html_escape(fs::path(result.scene).filename().string()) << "</title>\n"
    << kPageCheck
    << "<style>body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse;font-size:"
       "13px}"
       "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}td.l,th.l{text-align:left}"
       ".runs{display:flex;flex-wrap:wrap;gap:12px}.run{font-size:12px}"
       ".run img{display:block;image-rendering:pixelated;width:"
    << result.width * 2 << "px;height:" << result.height * 2
    << "px}tr.failed{color:#a00}</style></head><body>\n";
  h << "<h1>" << html_escape(fs::path(result.scene).filename().string())
    << ": time against error</h1>\n";
  h << "<p>" << result.width << "x" << result.height << " pixels; target RMSE "
    << fixed(result.target_rmse * 255, 2) << "/255 against each engine's own reference.</p>\n<ul>";
  for (auto& line : summary_lines(result)) h << "<li>" << html_escape(line) << "</li>";
  h << "</ul>\n<h2>Time against error</h2>\n" << plot_svg(result);
  h << "\n<h2>Runs</h2>\n<table><tr><th class=l>run</th><th class=l>engine</th><th "
       "class=l>settings</th>"
       "<th>spp</th><th>wall s</th><th>CPU s</th><th>RMSE/255</th><th>PSNR dB</th><th>rel MSE</th>"
       "<th>worst/255</th><th>% &gt;1/255</th><th>% &gt;4/255</th><th>common RMSE/255</th>"
       "<th>common PSNR</th><th class=l>notes</th></tr>\n";
  for (auto& r : result.rows) {
    h << "<tr" << (r.ok ? "" : " class=failed") << "><td class=l>" << html_escape(r.id)
      << "</td><td class=l>" << r.engine << "</td><td class=l>" << html_escape(r.settings)
      << "</td><td>" << r.samples << "</td>";
    if (!r.ok) {
      h << "<td colspan=10></td><td class=l>" << html_escape(r.error) << "</td></tr>\n";
      continue;
    }
    h << "<td>" << fixed(r.wall_seconds, 3) << (r.derived_time ? "*" : "") << "</td><td>"
      << fixed(r.cpu_seconds, 3) << (r.derived_time ? "*" : "") << "</td>" << metric_cells(r.own);
    h << "<td>" << (r.common ? fixed(r.common->rmse * 255, 3) : "") << "</td><td>"
      << (r.common ? general(r.common->psnr) : "") << "</td><td class=l>";
    std::vector<std::string> notes;
    if (r.own_reference) notes.push_back("own reference");
    if (r.common_reference) notes.push_back("common reference");
    if (r.pareto) notes.push_back("Pareto");
    if (r.prefix) notes.push_back("prefix of one render");
    for (size_t i = 0; i < notes.size(); ++i) h << (i ? ", " : "") << notes[i];
    h << "</td></tr>\n";
  }
  h << "</table>\n<p>* derived time (see the notes).</p>\n";
  h << "<h2>Images</h2>\n<p>Each run above its difference from its engine's own reference "
       "(largest channel difference per pixel: black 0, red, yellow, white at "
    << fixed(result.heat_full_scale * 255, 0) << "/255 and beyond), all at twice their size.</p>\n"
    << "<div class=runs>\n";
  for (auto& r : result.rows) {
    if (!r.ok) continue;
    h << "<div class=run><img alt=\"" << html_escape(r.id) << "\" src=\"" << data_uri(dir / r.image)
      << "\">";
    if (!r.heat_map.empty())
      h << "<img alt=\"" << html_escape(r.id) << " heat map\" src=\"" << data_uri(dir / r.heat_map)
        << "\">";
    h << html_escape(r.engine + " " + r.settings) << "</div>\n";
  }
  h << "</div>\n<h2>Notes</h2>\n<ul>";
  for (auto& n : result.notes) h << "<li>" << html_escape(n) << "</li>";
  h << "</ul>\n<p id=\"page-check\">the page check did not run</p>\n</body></html>\n";
  return h.str();
}

}  // namespace

void mark_pareto(CompareResult& result) {
  for (auto& a : result.rows) {
    a.pareto = false;
    if (!a.ok || !a.own) continue;
    bool dominated = false;
    for (auto& b : result.rows) {
      if (&a == &b || !b.ok || !b.own || b.engine != a.engine) continue;
      bool as_good = b.wall_seconds <= a.wall_seconds && b.own->rmse <= a.own->rmse;
      bool better = b.wall_seconds < a.wall_seconds || b.own->rmse < a.own->rmse;
      dominated |= as_good && better;
    }
    a.pareto = !dominated;
  }
}

namespace {

// The fastest row of `engine` below its own reference within `rmse`, or nothing.
const CompareRow* cheapest_within(const CompareResult& result, const std::string& engine,
                                  double rmse) {
  const CompareRow* best = nullptr;
  for (auto& r : result.rows)
    if (r.engine == engine && r.ok && r.own && !r.own_reference && r.own->rmse <= rmse &&
        (!best || r.wall_seconds < best->wall_seconds))
      best = &r;
  return best;
}

// The lowest error of `engine`'s rows below its own reference (1e300 when it has none).
double lowest_error(const CompareResult& result, const std::string& engine) {
  double best = 1e300;
  for (auto& r : result.rows)
    if (r.engine == engine && r.ok && r.own && !r.own_reference) best = std::min(best, r.own->rmse);
  return best;
}

}  // namespace

std::vector<std::pair<std::string, const CompareRow*>> cheapest_within_target(
    const CompareResult& result) {
  std::vector<std::pair<std::string, const CompareRow*>> out;
  for (auto& e : result.engines) out.push_back({e, cheapest_within(result, e, result.target_rmse)});
  return out;
}

std::vector<std::string> summary_lines(const CompareResult& result) {
  std::vector<std::string> lines;
  const std::string target = fixed(result.target_rmse * 255, 2) + "/255";
  auto cheapest = cheapest_within_target(result);
  for (auto& [engine, row] : cheapest) {
    bool rendered = std::any_of(result.rows.begin(), result.rows.end(),
                                [&](auto& r) { return r.engine == engine && r.ok; });
    if (!rendered) {
      std::string why;
      for (auto& r : result.rows)
        if (r.engine == engine && !r.ok) why = r.error;
      lines.push_back(engine + ": not rendered: " + why);
    } else if (!row) {
      lines.push_back(engine + ": no setting below its reference reaches RMSE " + target);
    } else {
      lines.push_back(engine + ": cheapest within RMSE " + target + ": " + row->settings + " in " +
                      fixed(row->wall_seconds, 3) + " s" + (row->derived_time ? " (derived)" : "") +
                      " (RMSE " + fixed(row->own->rmse * 255, 3) + "/255)");
    }
  }
  // Equal error between two engines: the target when both reach it, otherwise the lowest
  // error both reach (each engine's error against its own reference).
  for (size_t i = 0; i < cheapest.size(); ++i)
    for (size_t j = i + 1; j < cheapest.size(); ++j) {
      const std::string &a = cheapest[i].first, &b = cheapest[j].first;
      const CompareRow *ra = cheapest[i].second, *rb = cheapest[j].second;
      std::string level = target;
      if (!ra || !rb) {
        double best_a = lowest_error(result, a), best_b = lowest_error(result, b);
        if (!(best_a < 1e300 && best_b < 1e300)) continue;
        const double both = std::max(best_a, best_b);
        ra = cheapest_within(result, a, both), rb = cheapest_within(result, b, both);
        level = fixed(both * 255, 2) + "/255 (the lowest error both reach)";
      }
      if (ra && rb && rb->wall_seconds > 0)
        lines.push_back("at RMSE " + level + ": " + a + " (" + ra->settings + ") takes " +
                        fixed(ra->wall_seconds / rb->wall_seconds, 2) + "x the time of " + b +
                        " (" + rb->settings + ")");
    }
  return lines;
}

std::vector<std::string> write_compare_report(const CompareResult& result, const fs::path& dir) {
  std::vector<std::string> written;

  std::ostringstream csv;
  csv << "id,engine,settings,samples,ok,error,wall_seconds,cpu_seconds,derived_time,prefix,"
         "own_reference,common_reference,pareto";
  for (auto side : {"own", "common"})
    for (auto m :
         {"rmse", "psnr", "rel_mse", "worst", "worst_x", "worst_y", "over_1_255", "over_4_255"})
      csv << "," << side << "_" << m;
  csv << ",image,heat_map\n";
  auto metric_fields = [](const std::optional<ImageMetrics>& m) {
    if (!m) return std::string(",,,,,,,,");
    return "," + general(m->rmse) + "," + general(m->psnr) + "," + general(m->rel_mse) + "," +
           general(m->worst) + "," + std::to_string(m->worst_x) + "," + std::to_string(m->worst_y) +
           "," + general(m->over_1) + "," + general(m->over_4);
  };
  for (auto& r : result.rows)
    csv << csv_field(r.id) << "," << r.engine << "," << csv_field(r.settings) << "," << r.samples
        << "," << (r.ok ? 1 : 0) << "," << csv_field(r.error) << ","
        << (r.ok ? fixed(r.wall_seconds, 4) : "") << "," << (r.ok ? fixed(r.cpu_seconds, 4) : "")
        << "," << r.derived_time << "," << r.prefix << "," << r.own_reference << ","
        << r.common_reference << "," << r.pareto << metric_fields(r.own) << metric_fields(r.common)
        << "," << r.image << "," << r.heat_map << "\n";
  write_text(dir / "compare.csv", csv.str());
  written.push_back((dir / "compare.csv").string());

  json rows = json::array();
  for (auto& r : result.rows)
    rows.push_back({{"id", r.id},
                    {"engine", r.engine},
                    {"settings", r.settings},
                    {"samples", r.samples},
                    {"ok", r.ok},
                    {"error", r.error},
                    {"wall_seconds", r.wall_seconds},
                    {"cpu_seconds", r.cpu_seconds},
                    {"derived_time", r.derived_time},
                    {"prefix", r.prefix},
                    {"own_reference", r.own_reference},
                    {"common_reference", r.common_reference},
                    {"pareto", r.pareto},
                    {"own", metrics_json(r.own)},
                    {"common", metrics_json(r.common)},
                    {"image", r.image},
                    {"heat_map", r.heat_map}});
  json cheapest = json::object();
  for (auto& [e, row] : cheapest_within_target(result))
    cheapest[e] = row ? json(row->id) : json(nullptr);
  json doc = {{"scene", result.scene},
              {"exported_pov", result.exported_pov},
              {"width", result.width},
              {"height", result.height},
              {"target_rmse", result.target_rmse},
              {"engines", result.engines},
              {"cheapest_within_target", cheapest},
              {"summary", summary_lines(result)},
              {"notes", result.notes},
              {"rows", rows}};
  write_text(dir / "compare.json", doc.dump(2) + "\n");
  written.push_back((dir / "compare.json").string());

  write_plot_png(result, dir / "plot.png");
  written.push_back((dir / "plot.png").string());
  write_sheet_png(result, dir, dir / "sheet.png");
  written.push_back((dir / "sheet.png").string());
  write_text(dir / "index.html", page(result, dir));
  written.push_back((dir / "index.html").string());
  return written;
}

}  // namespace dispatcher
