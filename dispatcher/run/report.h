// What a run did: per bucket, per rank, and the two maps of the paper's Figure 1.
#pragma once

#include "dispatcher/run/job.h"
#include "dispatcher/run/partition.h"

#include <string>
#include <vector>

namespace dispatcher {

struct BucketRecord {
  Bucket bucket;
  int rank = 0;
  double seconds = 0;           // engine time
  double start = 0, end = 0;    // seconds since the job started, as the rank measured them
  int attempts = 0;
  long long bad_samples = 0;
  double cpu_seconds = 0;       // the engine's CPU time for it
};

struct RankRecord {
  int rank = 0;
  std::string host;
  int engine_starts = 0;
  double cpu_seconds = 0;
  int buckets = 0;
  double busy_seconds = 0;
};

struct RunReport {
  Job job;
  Partition partition;          // for the bucket sizes actually used
  int ranks = 1;                // MPI ranks, master included
  double wall_seconds = 0;
  double master_cpu_seconds = 0;
  std::vector<std::string> features;
  std::vector<BucketRecord> buckets;  // in bucket order
  std::vector<RankRecord> workers;
  std::vector<std::string> outputs;   // images written
};

// Writes <base>.report.json, <base>.complexity.png and <base>.nodes.png; returns the paths.
std::vector<std::string> write_report(const RunReport& report);

// A colour per rank, distinct for neighbours (golden-ratio hues).
void rank_colour(int rank, float rgb[3]);

}  // namespace dispatcher
