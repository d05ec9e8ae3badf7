#include "dispatcher/run/progress.h"

#include "dispatcher/core/clock.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>

namespace dispatcher {

Progress::Progress(int total, bool enabled)
    : total_(total), enabled_(enabled), tty_(isatty(STDERR_FILENO)), start_(now_seconds()) {}

void Progress::bucket_done(int rank) {
  ++done_;
  ++per_rank_[rank];
  print(false);
}

void Progress::print(bool force) {
  if (!enabled_) return;
  double t = now_seconds(), elapsed = t - start_;
  int tenth = total_ ? done_ * 10 / total_ : 10;
  // A terminal gets a fresh line at most ten times a second; a log gets one per tenth done.
  if (!force && (tty_ ? t - last_print_ < 0.1 : tenth == last_tenth_)) return;
  last_print_ = t;
  last_tenth_ = tenth;
  double eta = done_ ? elapsed * (total_ - done_) / done_ : 0;
  std::string ranks;
  for (auto& [r, n] : per_rank_) ranks += " r" + std::to_string(r) + ":" + std::to_string(n);
  std::fprintf(stderr, "%sbuckets %d/%d (%3d%%) elapsed %.1fs eta %.1fs |%s%s",
               tty_ ? "\r\033[K" : "", done_, total_, total_ ? done_ * 100 / total_ : 100, elapsed,
               eta, ranks.c_str(), tty_ ? "" : "\n");
  std::fflush(stderr);
}

void Progress::finish() {
  if (last_tenth_ != 10 || tty_) print(true);
  if (enabled_ && tty_) std::fprintf(stderr, "\n");
}

void Progress::nodes(const std::vector<RankRecord>& workers) {
  if (!enabled_) return;
  for (const RankRecord& w : workers)
    std::fprintf(stderr,
                 "  rank %d on %s: %d core(s), load %.2f -> %.2f, %d bucket(s), %.1f s CPU\n",
                 w.rank, w.host.empty() ? "?" : w.host.c_str(), w.cores, w.load_start, w.load_end,
                 w.buckets, w.cpu_seconds);
}

}  // namespace dispatcher
