// `dispatcher simulate --advise`: every rank count (powers of two over a range) x bucket kind
// and size x schedule, simulated over the same master; the best settings per rank count, the
// rank count past which efficiency falls under the threshold, a plot and a page.
#include "dispatcher/core/errors.h"
#include "dispatcher/core/files.h"
#include "dispatcher/run/report_charts.h"
#include "dispatcher/simulate/simulate.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

struct Series {  // one bucket kind and size: the best schedule's result at each rank count
  std::string kind;
  int size = 0;
  std::string label() const { return fmt::format("{} {}", kind, size); }
  std::vector<SimulateResult> best;  // by rank count
};

std::vector<int> rank_counts(int from, int to) {
  if (from < 1 || to < from)
    throw Error(fmt::format("--ranks-range: {}-{} is not a range of rank counts", from, to));
  std::vector<int> n{from};
  for (long long p = 1; p <= to; p *= 2)
    if (p > from && p < to) n.push_back(int(p));
  if (to != from) n.push_back(to);
  return n;
}

// Efficiency (left) and makespan (right, logarithmic) against ranks (logarithmic), one line
// per series, the threshold dashed.
void plot(const fs::path& path, const std::vector<Series>& series, const std::vector<int>& ranks,
          double threshold) {
  const int pw = 460, ph = 300, left = 56, top = 30, gap = 80, bottom = 44;
  const int legend = 20 * int(series.size()) + 10;
  Picture c(left + pw + gap + pw + 20, top + ph + bottom + legend);
  const float axis[3] = {0.7f, 0.7f, 0.7f}, faint[3] = {0.25f, 0.25f, 0.25f};
  const double lx0 = std::log2(ranks.front()),
               lx1 = std::log2(std::max(ranks.back(), ranks.front() + 1));
  double lo = 1e300, hi = 0;
  for (auto& s : series)
    for (auto& r : s.best) lo = std::min(lo, r.makespan), hi = std::max(hi, r.makespan);
  const double ly0 = std::floor(std::log10(std::max(1e-9, lo))),
               ly1 = std::ceil(std::log10(std::max(hi, lo * 1.01)));
  auto X = [&](int panel, int n) {
    return left + panel * (pw + gap) + int(std::lround((std::log2(n) - lx0) / (lx1 - lx0) * pw));
  };
  auto Yeff = [&](double e) { return top + ph - int(std::lround(std::clamp(e, 0.0, 1.0) * ph)); };
  auto Ymk = [&](double m) {
    return top + ph -
           int(std::lround((std::log10(std::max(m, 1e-12)) - ly0) / std::max(1e-9, ly1 - ly0) *
                           ph));
  };
  for (int panel = 0; panel < 2; ++panel) {
    const int x0 = left + panel * (pw + gap);
    c.line(x0, top + ph, x0 + pw, top + ph, axis);
    c.line(x0, top, x0, top + ph, axis);
    for (int n : ranks) {
      c.line(X(panel, n), top, X(panel, n), top + ph - 1, faint);
      c.text(X(panel, n), top + ph + 6, std::to_string(n), TextAlignX::Center, TextAlignY::Top);
    }
    c.text(x0 + pw / 2, top + ph + 24, "worker ranks", TextAlignX::Center, TextAlignY::Top);
  }
  c.text(left, 12, "efficiency (ideal / makespan)");
  for (int k = 0; k <= 10; k += 2) {
    const double e = k / 10.0;
    c.line(left - 4, Yeff(e), left, Yeff(e), axis);
    c.text(left - 6, Yeff(e), fmt::format("{:.1f}", e), TextAlignX::Right);
  }
  const float dash[3] = {0.9f, 0.9f, 0.9f};
  for (int x = left; x < left + pw; x += 8)
    c.line(x, Yeff(threshold), x + 3, Yeff(threshold), dash);
  const int mx0 = left + pw + gap;
  c.text(mx0, 12, "makespan (seconds)");
  for (double d = ly0; d <= ly1 + 1e-9; d += 1) {
    const double m = std::pow(10.0, d);
    c.line(mx0 - 4, Ymk(m), mx0, Ymk(m), axis);
    c.text(mx0 - 6, Ymk(m), fmt::format("{:g}", m), TextAlignX::Right);
  }
  for (size_t i = 0; i < series.size(); ++i) {
    float col[3];
    rank_colour(int(i) + 1, col);
    const auto& s = series[i];
    for (size_t k = 1; k < s.best.size(); ++k) {
      c.line(X(0, ranks[k - 1]), Yeff(s.best[k - 1].efficiency), X(0, ranks[k]),
             Yeff(s.best[k].efficiency), col);
      c.line(X(1, ranks[k - 1]), Ymk(s.best[k - 1].makespan), X(1, ranks[k]),
             Ymk(s.best[k].makespan), col);
    }
    const int ly = top + ph + bottom + 10 + 20 * int(i);
    c.box(left, ly - 4, left + 18, ly + 4, col);
    c.text(left + 26, ly, s.label() + " (best schedule at each rank count)");
  }
  c.write(path);
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (char ch : s)
    o += ch == '<' ? "&lt;" : ch == '>' ? "&gt;" : ch == '&' ? "&amp;" : std::string(1, ch);
  return o;
}

}  // namespace

int run_advise(const AdviseOptions& a) {
  const std::vector<int> ranks = rank_counts(a.ranks_from, a.ranks_to);
  std::vector<std::pair<std::string, int>> kinds;
  const std::string base_kind = a.base.bucket.empty() ? "tiles" : a.base.bucket;
  for (int s : a.sizes.empty() ? std::vector<int>{16, 32, 64, 128} : a.sizes)
    kinds.push_back({base_kind, s});
  const std::vector<std::string> schedules =
      a.schedules.empty() ? std::vector<std::string>{"sequential", "cost", "split", "duplicate"}
                          : a.schedules;
  if (!(a.threshold > 0 && a.threshold <= 1))
    throw Error(fmt::format("--threshold: {} is not in (0, 1]", a.threshold));

  std::vector<Series> series;
  std::vector<SimulateResult> best_at(ranks.size());
  std::vector<std::string> best_kind(ranks.size());
  for (auto& [kind, size] : kinds) {
    Series s{kind, size, {}};
    for (size_t i = 0; i < ranks.size(); ++i) {
      SimulateResult best;
      for (const std::string& policy : schedules) {
        SimulateOptions o = a.base;
        o.ranks = ranks[i], o.bucket = kind, o.bucket_size = size, o.schedule = policy;
        o.report_out.clear();
        const SimulateResult r = simulate(o);
        if (best.makespan == 0 || r.makespan < best.makespan) best = r;
      }
      std::fprintf(stderr, "simulate: %5d ranks, %s %d: best %s, efficiency %.3f\n", ranks[i],
                   kind.c_str(), size, best.schedule.c_str(), best.efficiency);
      if (best_at[i].makespan == 0 || best.makespan < best_at[i].makespan)
        best_at[i] = best, best_kind[i] = s.label();
      s.best.push_back(best);
    }
    series.push_back(std::move(s));
  }

  // The last rank count at which the best settings still reach the threshold.
  int knee = -1;
  for (size_t i = 0; i < ranks.size(); ++i)
    if (best_at[i].efficiency >= a.threshold) knee = int(i);
  std::string table =
      fmt::format("{:>6} {:>14} {:>11} {:>11} {:>10} {:>8} {:>10}\n", "ranks", "bucket", "schedule",
                  "makespan_s", "ideal_s", "effic.", "master_%");
  for (size_t i = 0; i < ranks.size(); ++i) {
    const auto& r = best_at[i];
    table += fmt::format("{:>6} {:>14} {:>11} {:>11.3f} {:>10.3f} {:>8.3f} {:>10.1f}\n", ranks[i],
                         best_kind[i], r.schedule, r.makespan, r.ideal, r.efficiency,
                         100 * r.master_busy / std::max(1e-12, r.makespan));
  }
  std::string advice;
  if (knee < 0)
    advice = fmt::format(
        "no rank count from {} reaches efficiency {:.2f}: the frame is too small "
        "for {} ranks, or the master or the network is the limit",
        ranks.front(), a.threshold, ranks.front());
  else
    advice = fmt::format(
        "advice: {} buckets, schedule {}; up to {} worker ranks (efficiency {:.3f}); "
        "past that the efficiency falls under {:.2f}",
        best_kind[size_t(knee)], best_at[size_t(knee)].schedule, ranks[size_t(knee)],
        best_at[size_t(knee)].efficiency, a.threshold);
  std::printf("%s%s\n", table.c_str(), advice.c_str());

  fs::path out = a.out;
  if (out.empty()) {
    std::string name = a.base.report.string();
    const std::string suffix = ".report.json";
    if (name.size() > suffix.size() && name.ends_with(suffix))
      name.resize(name.size() - suffix.size());
    out = name + ".advice";
  }
  fs::path png = out, html = out;
  png += ".png", html += ".html";
  plot(png, series, ranks, a.threshold);
  std::string page =
      "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>Cluster "
      "advice</title></head><body>\n";
  page += "<h1>Cluster advice for " + html_escape(a.base.report.string()) + "</h1>\n";
  page += "<p>" + html_escape(advice) + "</p>\n";
  page += "<img src=\"" + html_escape(png.filename().string()) +
          "\" alt=\"efficiency and makespan against ranks\">\n";
  page += "<pre>" + html_escape(table) + "</pre>\n</body></html>\n";
  write_text_atomically(html, page);
  std::printf("plot: %s\npage: %s\n", png.string().c_str(), html.string().c_str());
  return 0;
}

}  // namespace dispatcher
