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
  double seconds = 0;         // engine time
  double start = 0, end = 0;  // seconds since the job started, as the rank measured them
  int attempts = 0;
  long long bad_samples = 0;
  double cpu_seconds = 0;  // the engine's CPU time for it
  int parts = 0;           // cut into this many parts at the tail (their records follow)
  int part_of = -1;        // a part: the bucket it was cut from
};

struct RankRecord {
  int rank = 0;
  std::string host;
  int cores = 0;                        // of its host
  double load_start = 0, load_end = 0;  // its host's load average when ready and at the end
  int engine_starts = 0;
  double cpu_seconds = 0;
  std::uint64_t peak_rss_bytes = 0;         // the rank's own peak resident set
  std::uint64_t engine_peak_rss_bytes = 0;  // its largest engine process's (0: none ran)
  int cancelled_buckets = 0;  // copies it stopped when another rank's came first (or at stop)
  int buckets = 0;
  double busy_seconds = 0;
  double ready_seconds = 0;     // from the job's start to its hello (engine prepared)
  double transfer_seconds = 0;  // from its results' ends to the master's receipt of them
  int dropped = 0;              // its results that came second (a duplicate): not used
  double dropped_seconds = 0;   // the time it spent on them (part of busy_seconds)
};

// A rank that left the job: lost (no word within rank_timeout) or blocklisted.
struct RankExit {
  int rank = 0;
  std::string host;
  double at = 0;          // seconds since the job's start
  std::vector<int> held;  // buckets it held, given to the others
  std::string reason;
};

// One failed attempt at a bucket (it was retried, or ended the job).
struct FailureRecord {
  int bucket = 0, frame = 0, rank = 0;
  std::string host;
  double at = 0;  // seconds since the job's start
  std::string error;
};

struct RunReport {
  Job job;
  Partition partition;        // for the bucket sizes actually used
  int ranks = 1;              // MPI ranks, master included
  double wall_seconds = 0;    // to the workers' farewells
  double frames_seconds = 0;  // to the last bucket in (every frame written): the makespan
  double master_cpu_seconds = 0;
  std::vector<std::string> features;
  std::vector<std::string> notes;  // the engines' warnings, each once
  std::vector<FailureRecord> failures;
  std::vector<BucketRecord> buckets;  // in bucket order (the parts of cut buckets after them)
  std::vector<BucketRecord> dropped;  // results that came second: rendered, not used
  std::vector<RankRecord> workers;
  std::vector<std::string> outputs;  // images written
  double journal_seconds = 0;        // the master's time writing and flushing the journal
  int resumed_buckets = 0;           // taken from the journal of an earlier run
  int rejected_results = 0;          // results that did not match their bucket: never merged
  int duplicate_results = 0;         // late copies of buckets already done
  std::vector<RankExit> lost_ranks, blocklisted;
};

// Writes <base>.report.json, <base>.complexity.png, <base>.nodes.png and, last, the page that
// shows them all, <base>.report.html; returns the paths (the JSON first, the page last).
std::vector<std::string> write_report(const RunReport& report);

// A colour per rank, distinct for neighbours (golden-ratio hues).
void rank_colour(int rank, float rgb[3]);
std::string rank_colour_hex(int rank);  // the same as "#rrggbb", for pages

}  // namespace dispatcher
