#include "dispatcher/run/report.h"

#include "dispatcher/core/files.h"
#include "dispatcher/core/labels.h"
#include "dispatcher/run/film.h"
#include "dispatcher/run/report_charts.h"
#include "dispatcher/run/report_page.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

namespace dispatcher {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json job_json(const Job& j, const Partition& p) {
  json e;
  for (auto& [k, v] : j.engine_options.values) {
    const std::string& key = k;  // clang 14 cannot capture a structured binding
    std::visit([&](auto& x) { e[key] = x; }, v);
  }
  // Where the values the scene can supply came from: the user, the scene file, or defaults.
  json origins;
  for (auto* k : {"width", "height", "spp", "frames", "bit_depth", "bucket_size", "prefetch"})
    origins[k] = j.origin_of(k);
  json display = nullptr;  // PNG/TIFF through the scene's colour management
  if (j.display)
    display = {{"config", j.display->config},     {"display", j.display->display},
               {"view", j.display->view},         {"look", j.display->look},
               {"exposure", j.display->exposure}, {"gamma", j.display->gamma}};
  return {{"job_file", j.job_file.string()},
          {"scene", j.scene.string()},
          {"engine", j.engine},
          {"output", j.output.string()},
          {"width", j.width},
          {"height", j.height},
          {"frames", j.frames},
          {"bucket", to_string(j.bucket)},
          {"tile_size", p.tile_size},
          {"samples_per_bucket", p.samples_per_bucket},
          {"spp", j.spp},
          {"seed", j.seed},
          {"prefetch", j.prefetch},
          {"threads", j.threads},
          {"schedule", to_string(j.schedule)},
          {"bit_depth", j.bit_depth},
          {"engine_memory_limit", j.engine_memory_limit},
          {"origins", origins},
          {"display_transform", display},
          {"engine_options", e}};
}

json bucket_json(const BucketRecord& b) {
  json j = {{"id", b.bucket.id},
            {"frame", b.bucket.frame},
            {"rect", {b.bucket.rect.x0, b.bucket.rect.y0, b.bucket.rect.x1, b.bucket.rect.y1}},
            {"samples", {b.bucket.sample_begin, b.bucket.sample_end}},
            {"rank", b.rank},
            {"seconds", b.seconds},
            {"start", b.start},
            {"end", b.end},
            {"attempts", b.attempts},
            {"bad_samples", b.bad_samples},
            {"cpu_seconds", b.cpu_seconds}};
  if (b.parts) j["parts"] = b.parts;
  if (b.part_of >= 0) j["part_of"] = b.part_of;
  return j;
}

fs::path beside(const fs::path& base, const char* suffix) {
  fs::path p = base;
  p += suffix;
  return p;
}

}  // namespace

void rank_colour(int rank, float rgb[3]) {
  if (rank < 0) {  // no rank rendered it (a bucket resumed from the journal): grey
    rgb[0] = rgb[1] = rgb[2] = 0.5f;
    return;
  }
  double hue = std::fmod(rank * 0.618033988749895, 1.0) * 6.0;
  double s = 0.75, v = 0.95;
  int i = int(hue);
  double f = hue - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r[6] = {v, q, p, p, t, v}, g[6] = {t, v, v, q, p, p}, b[6] = {p, p, t, v, v, q};
  rgb[0] = float(r[i % 6]), rgb[1] = float(g[i % 6]), rgb[2] = float(b[i % 6]);
}

std::string rank_colour_hex(int rank) {
  float c[3];
  rank_colour(rank, c);
  return fmt::format("#{:02x}{:02x}{:02x}", int(c[0] * 255 + 0.5f), int(c[1] * 255 + 0.5f),
                     int(c[2] * 255 + 0.5f));
}

std::vector<std::string> write_report(const RunReport& rr) {
  const Job& job = rr.job;
  fs::path base = rr.job.report_base();
  std::vector<std::string> written;

  const fs::path json_path = beside(base, ".report.json"),
                 complexity = beside(base, ".complexity.png"),
                 nodes_path = beside(base, ".nodes.png"), timeline = beside(base, ".timeline.png"),
                 bars = beside(base, ".buckets.png");
  json buckets = json::array(), dropped = json::array();
  for (auto& b : rr.buckets) buckets.push_back(bucket_json(b));
  for (auto& b : rr.dropped) dropped.push_back(bucket_json(b));
  auto exits = [](const std::vector<RankExit>& v) {
    json a = json::array();
    for (auto& e : v)
      a.push_back({{"rank", e.rank},
                   {"host", e.host},
                   {"at", e.at},
                   {"held", e.held},
                   {"reason", e.reason}});
    return a;
  };
  json workers = json::array();
  long long bad = 0;
  for (auto& b : rr.buckets) bad += b.bad_samples;
  // Where each rank's time went: engine start-up, rendering, results in transit, and waiting
  // for work (the rest of the run's wall time).
  for (auto& w : rr.workers)
    workers.push_back({{"rank", w.rank},
                       {"host", w.host},
                       {"cores", w.cores},
                       {"load_average", {w.load_start, w.load_end}},
                       {"engine_starts", w.engine_starts},
                       {"cpu_seconds", w.cpu_seconds},
                       {"peak_rss_bytes", w.peak_rss_bytes},
                       {"engine_peak_rss_bytes", w.engine_peak_rss_bytes},
                       {"cancelled_buckets", w.cancelled_buckets},
                       {"buckets", w.buckets},
                       {"busy_seconds", w.busy_seconds},
                       {"ready_seconds", w.ready_seconds},
                       {"startup_seconds", w.ready_seconds},
                       {"transfer_seconds", w.transfer_seconds},
                       {"waiting_seconds", std::max(0.0, rr.wall_seconds - w.ready_seconds -
                                                             w.busy_seconds - w.transfer_seconds)},
                       {"dropped", w.dropped},
                       {"dropped_seconds", w.dropped_seconds}});
  json failures = json::array();
  for (auto& f : rr.failures)
    failures.push_back({{"bucket", f.bucket},
                        {"frame", f.frame},
                        {"rank", f.rank},
                        {"host", f.host},
                        {"at", f.at},
                        {"error", f.error}});
  json doc = {
      {"job", job_json(job, rr.partition)},
      {"ranks", rr.ranks},
      {"wall_seconds", rr.wall_seconds},
      {"frames_seconds", rr.frames_seconds},
      {"master_cpu_seconds", rr.master_cpu_seconds},
      {"master_cpu_share", rr.wall_seconds > 0 ? rr.master_cpu_seconds / rr.wall_seconds : 0},
      {"features", rr.features},
      {"notes", rr.notes},
      {"failures", failures},
      {"bad_samples", bad},
      {"outputs", rr.outputs},
      {"journal_seconds", rr.journal_seconds},
      {"resumed_buckets", rr.resumed_buckets},
      {"rejected_results", rr.rejected_results},
      {"duplicate_results", rr.duplicate_results},
      {"lost_ranks", exits(rr.lost_ranks)},
      {"blocklisted", exits(rr.blocklisted)},
      {"images",
       {{"complexity", complexity.string()},
        {"nodes", nodes_path.string()},
        {"timeline", timeline.string()},
        {"buckets_per_rank", bars.string()}}},
      {"workers", workers},
      {"buckets", buckets},
      {"dropped", dropped}};
  written.push_back(json_path.string());

  // Complexity map: seconds per pixel, summed over frames and sample ranges, as grey.
  int w = job.width, h = job.height;
  std::vector<double> cost(size_t(w) * h, 0.0);
  std::vector<double> colour(size_t(w) * h * 3, 0.0), colour_weight(size_t(w) * h, 0.0);
  for (auto& b : rr.buckets) {
    if (b.parts > 0) continue;  // its parts hold its time and its ranks
    const Rect& r = b.bucket.rect;
    double per_pixel = b.seconds / double(std::max(1LL, r.area()));
    float c[3];
    rank_colour(b.rank, c);
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) {
        size_t p = size_t(y) * w + x;
        cost[p] += per_pixel;
        for (int k = 0; k < 3; ++k) colour[p * 3 + k] += c[k] * b.bucket.samples();
        colour_weight[p] += b.bucket.samples();
      }
  }
  double most = *std::max_element(cost.begin(), cost.end());
  std::vector<float> grey(size_t(w) * h * 3);
  for (size_t p = 0; p < cost.size(); ++p)
    for (int k = 0; k < 3; ++k) grey[p * 3 + k] = most > 0 ? float(cost[p] / most) : 0.f;
  write_display_png(complexity, w, h, grey);
  written.push_back(complexity.string());

  // Node map: which rank rendered each pixel (a blend where several shared it), and a legend.
  std::vector<int> ranks;
  for (auto& b : rr.buckets)
    if (b.parts == 0) ranks.push_back(b.rank);
  std::sort(ranks.begin(), ranks.end());
  ranks.erase(std::unique(ranks.begin(), ranks.end()), ranks.end());
  // The legend: a swatch and "rank N on HOST" per rank, as many to a row as the width takes.
  std::map<int, std::string> labels;
  for (int r : ranks) labels[r] = "rank " + std::to_string(r);
  for (const RankRecord& w : rr.workers)
    if (labels.count(w.rank) && !w.host.empty()) labels[w.rank] += " on " + w.host;
  const int text = 12, swatch = 10;
  int label_w = 0;
  for (int r : ranks) label_w = std::max(label_w, label_width(labels[r], text, kLabelFont));
  const int entry_w = swatch + 4 + label_w + 10, row_h = text + 8;
  int per_row = std::max(1, w / entry_w);
  int legend_h = int((ranks.size() + per_row - 1) / per_row) * row_h + 4;
  int H = h + legend_h;
  std::vector<float> nodes(size_t(w) * H * 3, 0.08f);
  for (size_t p = 0; p < colour_weight.size(); ++p)
    for (int k = 0; k < 3; ++k)
      nodes[p * 3 + k] = colour_weight[p] > 0 ? float(colour[p * 3 + k] / colour_weight[p]) : 0.f;
  for (size_t i = 0; i < ranks.size(); ++i) {
    int x = int(i % per_row) * entry_w + 4, y = h + 4 + int(i / per_row) * row_h;
    float c[3];
    rank_colour(ranks[i], c);
    const int top = y + (row_h - swatch) / 2;
    fill_box(nodes, w, x, top, x + swatch - 1, top + swatch - 1, c);
    const float white[3] = {1.f, 1.f, 1.f};
    draw_label(nodes, w, x + swatch + 4, y + row_h / 2, labels[ranks[i]], text, white, kLabelFont,
               TextAlignX::Left, TextAlignY::Center);
  }
  write_display_png(nodes_path, w, H, nodes);
  written.push_back(nodes_path.string());

  write_timeline(timeline, rr);
  written.push_back(timeline.string());
  write_bucket_bars(bars, rr);
  written.push_back(bars.string());
  // The JSON after the images, naming them: a page that shows it finds them there.
  write_text_atomically(json_path, doc.dump(2) + "\n");
  written.push_back(write_report_page(doc, base).string());
  return written;
}

}  // namespace dispatcher
