#include "dispatcher/compare/compare_report.h"

#include "adapters/engine.h"
#include "dispatcher/compare/compare_plot.h"
#include "dispatcher/core/html.h"
#include "dispatcher/core/labels.h"
#include "dispatcher/run/film.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

namespace dispatcher {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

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

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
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

std::string metric_cells(const std::optional<ImageMetrics>& m) {
  if (!m) return "<td></td><td></td><td></td><td></td><td></td><td></td>";
  return "<td>" + fixed(m->rmse * 255, 3) + "</td><td>" + general(m->psnr) + "</td><td>" +
         general(m->rel_mse) + "</td><td>" + fixed(m->worst * 255, 1) +
         fmt::format(" at ({},{})</td><td>", m->worst_x, m->worst_y) + fixed(100 * m->over_1, 2) +
         "</td><td>" + fixed(100 * m->over_4, 2) + "</td>";
}

std::string efficiency_text(const CompareRow& r, bool common) {
  const double e = render_efficiency(r, common);
  return e > 0 ? general(e) : "";
}

std::string page(const CompareResult& result, const fs::path& dir) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>compare: "
    << html_escape(fs::path(result.scene).filename().string()) << "</title>\n"
    << kPageCheckScript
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
       "<th>common PSNR</th><th>efficiency</th><th class=l>notes</th></tr>\n";
  for (auto& r : result.rows) {
    h << "<tr" << (r.ok ? "" : " class=failed") << "><td class=l>" << html_escape(r.id)
      << "</td><td class=l>" << r.engine << "</td><td class=l>" << html_escape(r.settings)
      << "</td><td>" << r.samples << "</td>";
    if (!r.ok) {
      h << "<td colspan=11></td><td class=l>" << html_escape(r.error);
      for (auto& n : r.notes) h << "; " << html_escape(n);
      h << "</td></tr>\n";
      continue;
    }
    h << "<td>" << fixed(r.wall_seconds, 3) << (r.derived_time ? "*" : "") << "</td><td>"
      << fixed(r.cpu_seconds, 3) << (r.derived_time ? "*" : "") << "</td>" << metric_cells(r.own);
    h << "<td>" << (r.common ? fixed(r.common->rmse * 255, 3) : "") << "</td><td>"
      << (r.common ? general(r.common->psnr) : "") << "</td><td>" << efficiency_text(r, false)
      << "</td><td class=l>";
    std::vector<std::string> notes;
    if (r.own_reference) notes.push_back("own reference");
    if (r.common_reference) notes.push_back("common reference");
    if (r.pareto) notes.push_back("Pareto");
    if (r.prefix) notes.push_back("prefix of one render");
    for (size_t i = 0; i < notes.size(); ++i) h << (i ? ", " : "") << notes[i];
    for (size_t i = 0; i < r.notes.size(); ++i)
      h << (i || !notes.empty() ? "; " : "") << html_escape(r.notes[i]);
    h << "</td></tr>\n";
  }
  h << "</table>\n<p>* derived time (see the notes).</p>\n";
  h << "<h2>Images</h2>\n<p>Each run above its difference from its engine's own reference "
       "(largest channel difference per pixel: black 0, red, yellow, white at "
    << fixed(result.heat_full_scale * 255, 0) << "/255 and beyond), all at twice their size.</p>\n"
    << "<div class=runs>\n";
  for (auto& r : result.rows) {
    if (!r.ok) continue;
    h << "<div class=run><img alt=\"" << html_escape(r.id) << "\" src=\""
      << data_uri_of_file(dir / r.image) << "\">";
    if (!r.heat_map.empty())
      h << "<img alt=\"" << html_escape(r.id) << " heat map\" src=\""
        << data_uri_of_file(dir / r.heat_map) << "\">";
    h << html_escape(r.engine + " " + r.settings) << "</div>\n";
  }
  h << "</div>\n<h2>Notes</h2>\n<ul>";
  for (auto& n : result.notes) h << "<li>" << html_escape(n) << "</li>";
  h << "</ul>\n" << kPageCheckElement << "</body></html>\n";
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

double render_efficiency(const CompareRow& r, bool common) {
  const std::optional<ImageMetrics>& m = common ? r.common : r.own;
  if (!r.ok || !m || !(m->rmse > 0) || !(r.wall_seconds > 0)) return 0;
  return 1 / (m->rmse * m->rmse * r.wall_seconds);
}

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
    const std::string& name = engine;  // clang 14 cannot capture a structured binding
    bool rendered = std::any_of(result.rows.begin(), result.rows.end(),
                                [&](auto& r) { return r.engine == name && r.ok; });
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
  csv << ",own_efficiency,common_efficiency,image,heat_map,notes\n";
  auto metric_fields = [](const std::optional<ImageMetrics>& m) {
    if (!m) return std::string(",,,,,,,,");
    return "," + general(m->rmse) + "," + general(m->psnr) + "," + general(m->rel_mse) + "," +
           general(m->worst) + fmt::format(",{},{}", m->worst_x, m->worst_y) + "," +
           general(m->over_1) + "," + general(m->over_4);
  };
  for (auto& r : result.rows)
    csv << csv_field(r.id) << "," << r.engine << "," << csv_field(r.settings) << "," << r.samples
        << "," << (r.ok ? 1 : 0) << "," << csv_field(r.error) << ","
        << (r.ok ? fixed(r.wall_seconds, 4) : "") << "," << (r.ok ? fixed(r.cpu_seconds, 4) : "")
        << "," << r.derived_time << "," << r.prefix << "," << r.own_reference << ","
        << r.common_reference << "," << r.pareto << metric_fields(r.own) << metric_fields(r.common)
        << "," << efficiency_text(r, false) << "," << efficiency_text(r, true) << "," << r.image
        << "," << r.heat_map << "," << csv_field(fmt::format("{}", fmt::join(r.notes, "; ")))
        << "\n";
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
                    {"efficiency", render_efficiency(r)},
                    {"common_efficiency", render_efficiency(r, true)},
                    {"image", r.image},
                    {"heat_map", r.heat_map},
                    {"notes", r.notes}});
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

  write_plot_png(result, dir / "plot.png", kLabelFont);
  written.push_back((dir / "plot.png").string());
  write_sheet_png(result, dir, dir / "sheet.png", kLabelFont);
  written.push_back((dir / "sheet.png").string());
  write_text(dir / "index.html", page(result, dir));
  written.push_back((dir / "index.html").string());
  return written;
}

}  // namespace dispatcher
