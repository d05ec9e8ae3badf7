// What `dispatcher compare` found, and the files it writes: compare.csv, compare.json,
// index.html (one self-contained page), plot.png and sheet.png.
#pragma once

#include "dispatcher/compare/metrics.h"

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace dispatcher {

struct CompareRow {
  std::string id;  // unique and file-safe, e.g. "builtin_spp-16"
  std::string engine;
  std::string settings;  // the swept values, e.g. "spp=16" ("defaults" when none)
  int samples = 0;       // the job's samples per pixel for this run
  bool ok = false;
  std::string error;                // why the engine could not render it
  std::vector<std::string> notes;   // what its scene lost on the way (a .blend's export)
  double wall_seconds = 0;          // measured, or derived for a prefix
  double cpu_seconds = 0;           // summed over ranks and engine processes; derived for a prefix
  bool prefix = false;              // the first `samples` samples of a longer run, not a render
  bool derived_time = false;        // times are that run's share (see CompareResult::notes)
  std::string image;                // PNG, relative to the report's directory
  std::string heat_map;             // against its engine's own reference, relative
  std::optional<ImageMetrics> own;  // against its engine's own reference
  std::optional<ImageMetrics> common;  // against the common reference
  bool own_reference = false, common_reference = false;
  bool pareto = false;  // no row of its engine is both as fast and as close, and better
};

struct CompareResult {
  std::string scene;
  std::string exported_pov;  // a .blend's POV-Ray export (relative), when there was one
  int width = 0, height = 0;
  double target_rmse = 1.0 / 255;
  float heat_full_scale = 16.f / 255;
  std::vector<std::string> engines;
  std::vector<CompareRow> rows;
  std::vector<std::string> notes;  // how the numbers were made
};

// Render efficiency as users count it: 1 / (MSE x wall seconds), MSE against the engine's own
// reference (`common`: against the common one), so that a setting twice as fast at the same error
// or at half the MSE in the same time counts twice as efficient. 0 when it cannot be told (no
// metrics, no error: the reference itself, or no time).
double render_efficiency(const CompareRow& row, bool common = false);

// Marks each engine's Pareto front (wall seconds against RMSE to its own reference).
void mark_pareto(CompareResult& result);

// For each engine, its cheapest row within the target against its own reference, or nothing.
std::vector<std::pair<std::string, const CompareRow*>> cheapest_within_target(
    const CompareResult& result);

// The trade in a few lines: each engine's cheapest setting within the target and the ratio of
// times between engines at that error.
std::vector<std::string> summary_lines(const CompareResult& result);

// Writes the five files into `dir` (each to a temporary name, then renamed); returns the paths.
// Throws Error.
std::vector<std::string> write_compare_report(const CompareResult& result,
                                              const std::filesystem::path& dir);

}  // namespace dispatcher
