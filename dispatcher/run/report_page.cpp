#include "dispatcher/run/report_page.h"

#include "dispatcher/core/errors.h"
#include "dispatcher/core/files.h"
#include "dispatcher/core/html.h"
#include "dispatcher/core/image_read.h"
#include "dispatcher/core/memory.h"
#include "dispatcher/run/film.h"
#include "dispatcher/run/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

namespace dispatcher {
namespace fs = std::filesystem;
using nlohmann::json;

const char* const kPageStyle = R"CSS(<style>
body{font-family:sans-serif;margin:1.2em;background:#fafafa;color:#222}
h1{font-size:1.35em;margin:0 0 .3em}h2{font-size:1.05em;margin:1.2em 0 .4em}
.sub{color:#555;font-size:13px;margin-bottom:.8em}
table{border-collapse:collapse;font-size:13px;background:#fff}
td,th{border:1px solid #ccc;padding:2px 7px;text-align:right}td.l,th.l{text-align:left}
th{background:#eee}.swatch{display:inline-block;width:.8em;height:.8em;margin-right:.4em;
vertical-align:-1px;border:1px solid #0004}
.images{display:flex;flex-wrap:wrap;gap:14px;align-items:flex-start}
figure{margin:0;font-size:12px;color:#444;max-width:100%}figure img{display:block;max-width:100%;
image-rendering:pixelated;border:1px solid #ccc;background:#222}
.bad{color:#a00}#page-check{color:#888;font-size:11px;margin-top:2em}
ul{margin:.2em 0;padding-left:1.4em;font-size:13px}
</style>
)CSS";

namespace {

// An image as a data: URI: a PNG as it is; another format (TIFF, EXR) converted to an 8-bit
// sRGB PNG, since browsers show neither. Empty when the file is not there.
std::string image_uri(const fs::path& path) {
  if (!fs::exists(path)) return {};
  if (lower_extension(path) == ".png") return data_uri_of_file(path);
  const DecodedImage file = read_image(path);
  const int w = file.width, h = file.height, n = file.channels;
  const std::vector<float>& px = file.pixels;
  const bool linear = file.float_file;
  std::vector<unsigned char> rgb(size_t(w) * h * 3);
  for (size_t p = 0; p < size_t(w) * h; ++p)
    for (int k = 0; k < 3; ++k) {
      const float v = px[p * n + std::min(k, n - 1)];
      rgb[p * 3 + k] = static_cast<unsigned char>(
          std::lround(255 * (linear ? srgb_encode(v) : std::clamp(v, 0.f, 1.f))));
    }
  return data_uri(png_bytes(w, h, rgb));
}

std::string figure(const std::string& uri, const std::string& alt, const std::string& caption) {
  return "<figure><img alt=\"" + html_escape(alt) + "\" src=\"" + uri + "\"><figcaption>" +
         html_escape(caption) + "</figcaption></figure>\n";
}

// What each image the report may list shows; another name is shown under its own name.
std::string caption_of(const std::string& name) {
  static const std::map<std::string, std::string> known{
      {"complexity", "complexity map: render time per pixel (white: the most expensive)"},
      {"nodes", "node map: which rank rendered each bucket"},
      {"timeline", "timeline: one row per rank, one box per bucket"},
      {"buckets_per_rank", "buckets per node"}};
  if (auto it = known.find(name); it != known.end()) return it->second;
  std::string s = name;
  std::replace(s.begin(), s.end(), '_', ' ');
  return s;
}

// The frames to show: all of a short animation, an even spread of a long one.
std::vector<std::string> shown_outputs(const json& outputs, size_t most) {
  std::vector<std::string> all;
  for (auto& o : outputs) all.push_back(o.get<std::string>());
  if (all.size() <= most) return all;
  std::vector<std::string> some;
  for (size_t i = 0; i < most; ++i) some.push_back(all[i * (all.size() - 1) / (most - 1)]);
  return some;
}

std::string list(const json& items) {
  if (items.empty()) return "<p class=sub>none</p>\n";
  std::string s = "<ul>";
  for (auto& i : items) s += "<li>" + html_escape(i.get<std::string>()) + "</li>";
  return s + "</ul>\n";
}

}  // namespace

std::string report_page(const json& r) {
  const json& job = r.at("job");
  const std::string output = fs::path(job.value("output", "")).filename().string();
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>render report: "
    << html_escape(output) << "</title>\n<link rel=\"icon\" href=\"data:,\">\n"
    << kPageCheckScript << kPageStyle << "</head><body>\n";
  h << "<h1>" << html_escape(output) << "</h1>\n<div class=sub>"
    << html_escape(job.value("scene", "")) << " &middot; " << html_escape(job.value("engine", ""))
    << " &middot; " << job.value("width", 0) << "&times;" << job.value("height", 0) << " &middot; "
    << job.value("spp", 0) << " spp &middot; " << job.at("frames").size() << " frame(s) &middot; "
    << html_escape(job.value("bucket", "")) << " buckets &middot; " << r.value("ranks", 0)
    << " MPI rank(s) &middot; " << fixed(r.value("wall_seconds", 0.0), 2) << " s wall &middot; "
    << "master CPU " << fixed(100 * r.value("master_cpu_share", 0.0), 1) << " % of wall</div>\n";

  // The images: the frames written, then every image the report lists.
  h << "<div class=images>\n";
  const json outputs = r.value("outputs", json::array());
  const auto shown = shown_outputs(outputs, 12);
  for (const auto& o : shown)
    if (auto uri = image_uri(o); !uri.empty())
      h << figure(uri, fs::path(o).filename().string(), fs::path(o).filename().string());
  const json images = r.value("images", json::object());  // kept: items() refers to it
  for (auto& [name, path] : images.items())
    if (auto uri = image_uri(path.get<std::string>()); !uri.empty())
      h << figure(uri, name, caption_of(name));
  h << "</div>\n";
  if (shown.size() < outputs.size())
    h << "<p class=sub>" << shown.size() << " of " << outputs.size() << " frames shown</p>\n";

  // One row per rank.
  std::map<int, std::string> left;
  for (auto* key : {"lost_ranks", "blocklisted"})
    for (auto& e : r.value(key, json::array()))
      left[e.value("rank", 0)] =
          std::string(key == std::string("lost_ranks") ? "lost" : "blocklisted") + ": " +
          e.value("reason", "");
  std::map<int, int> failures;
  for (auto& f : r.value("failures", json::array())) ++failures[f.value("rank", 0)];
  const double wall = std::max(1e-9, r.value("wall_seconds", 0.0));
  h << "<h2>Ranks</h2>\n<table><tr><th>rank</th><th class=l>host</th><th>buckets</th>"
       "<th>busy s</th><th>busy share</th><th>ready s</th><th>CPU s</th><th>engine starts</th>"
       "<th>peak RSS</th><th>engine peak RSS</th><th>failures</th><th class=l>state</th></tr>\n";
  for (auto& w : r.value("workers", json::array())) {
    const int rank = w.value("rank", 0);
    const auto it = left.find(rank);
    h << "<tr><td><span class=swatch style=\"background:" << rank_colour_hex(rank) << "\"></span>"
      << rank << "</td><td class=l>" << html_escape(w.value("host", "")) << "</td><td>"
      << w.value("buckets", 0) << "</td><td>" << fixed(w.value("busy_seconds", 0.0), 2)
      << "</td><td>" << fixed(100 * w.value("busy_seconds", 0.0) / wall, 0) << " %</td><td>"
      << fixed(w.value("ready_seconds", 0.0), 2) << "</td><td>"
      << fixed(w.value("cpu_seconds", 0.0), 2) << "</td><td>" << w.value("engine_starts", 0)
      << "</td><td>" << format_bytes(w.value("peak_rss_bytes", std::uint64_t(0))) << "</td><td>"
      << format_bytes(w.value("engine_peak_rss_bytes", std::uint64_t(0))) << "</td><td>"
      << failures[rank] << "</td><td class=\"l" << (it != left.end() ? " bad" : "") << "\">"
      << html_escape(it != left.end() ? it->second : "worked to the end") << "</td></tr>\n";
  }
  h << "</table>\n";

  h << "<h2>Features the scene switched on</h2>\n" << list(r.value("features", json::array()));
  h << "<h2>Notes</h2>\n" << list(r.value("notes", json::array()));

  // Retries and failures.
  h << "<h2>Retries and failures</h2>\n<ul>";
  int retried = 0;
  for (auto& b : r.value("buckets", json::array())) retried += b.value("attempts", 0) > 1;
  h << "<li>" << retried << " bucket(s) needed more than one attempt</li>"
    << "<li>" << r.value("failures", json::array()).size() << " failed attempt(s)</li>"
    << "<li>" << r.value("resumed_buckets", 0) << " bucket(s) from an earlier run's journal</li>"
    << "<li>" << r.value("rejected_results", 0) << " result(s) rejected, "
    << r.value("duplicate_results", 0) << " late duplicate(s) dropped</li>"
    << "<li>" << r.value("bad_samples", 0) << " NaN or infinite sample(s) dropped</li></ul>\n";
  const json& failed = r.value("failures", json::array());
  if (!failed.empty()) {
    h << "<table><tr><th>bucket</th><th>frame</th><th>rank</th><th class=l>host</th>"
         "<th>at s</th><th class=l>error</th></tr>\n";
    for (auto& f : failed)
      h << "<tr><td>" << f.value("bucket", 0) << "</td><td>" << f.value("frame", 0) << "</td><td>"
        << f.value("rank", 0) << "</td><td class=l>" << html_escape(f.value("host", ""))
        << "</td><td>" << fixed(f.value("at", 0.0), 2) << "</td><td class=l>"
        << html_escape(f.value("error", "")) << "</td></tr>\n";
    h << "</table>\n";
  }
  for (auto* key : {"lost_ranks", "blocklisted"})
    for (auto& e : r.value(key, json::array()))
      h << "<p class=bad>rank " << e.value("rank", 0) << " (" << html_escape(e.value("host", ""))
        << ") " << (key == std::string("lost_ranks") ? "lost" : "blocklisted") << " at "
        << fixed(e.value("at", 0.0), 2) << " s, holding " << e.value("held", json::array()).size()
        << " bucket(s): " << html_escape(e.value("reason", "")) << "</p>\n";
  h << kPageCheckElement << "</body></html>\n";
  return h.str();
}

fs::path write_report_page(const json& report, const fs::path& base) {
  fs::path path = base;
  path += ".report.html";
  write_text_atomically(path, report_page(report));
  return path;
}

}  // namespace dispatcher
