// Progress on stderr: one updating line on a terminal, plain lines otherwise.
#pragma once

#include "dispatcher/run/report.h"

#include <map>
#include <string>
#include <vector>

namespace dispatcher {

class Progress {
public:
  Progress(int total, bool enabled);
  void bucket_done(int rank);
  void finish();
  // The closing summary, a line per worker: its host, cores, load average, buckets, CPU.
  void nodes(const std::vector<RankRecord>& workers);

private:
  void print(bool force);
  int total_, done_ = 0;
  bool enabled_, tty_;
  double start_, last_print_ = -1e9;
  int last_tenth_ = -1;
  std::map<int, int> per_rank_;
};

}  // namespace dispatcher
