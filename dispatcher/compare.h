// `dispatcher compare`: one scene, several engines and settings, each run an ordinary
// distributed render over the same ranks (every rank walks the same plan; rank 0 is the master
// of each run), then error against references, the report and the trade summarised.
#pragma once

#include "dispatcher/compare_report.h"
#include "dispatcher/job.h"

#include <mpi.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace dispatcher {

struct CompareOptions {
  std::filesystem::path input;  // scene (.pov, .blend) or job file
  std::vector<std::string> engines;
  std::vector<std::string> sweeps;  // "ENGINE.KEY=V1,V2,..."
  std::string reference;            // "ENGINE:KEY=V,KEY=V" or empty
  double target_rmse = 1.0 / 255;
  bool no_radiosity = false;  // a .blend's export without radiosity
  std::filesystem::path dir;
  std::vector<Setting> settings;  // common to every run (width, height, --set ...)
};

// One swept key of one engine, as the user wrote it and as a job setting.
struct SweepAxis {
  std::string engine;
  std::string shown_key;    // "spp", "antialias"
  std::string setting_key;  // "spp", "povray.antialias"
  bool samples = false;     // the engine's samples per pixel (a prefix sweep where it can)
  std::vector<std::string> values;
  std::string where;  // "command line (--sweep ...)"
};

// Throws Error naming the sweep, the key (with a did-you-mean) or the value.
SweepAxis parse_sweep(const std::string& text, const std::vector<std::string>& engines);

struct PlannedRender {
  std::string engine;
  std::filesystem::path input;  // the user's scene or job (a "scene" setting may replace it)
  std::vector<std::pair<std::string, std::string>> shown;  // swept key and value
  std::vector<Setting> settings;                           // on top of the common ones
  int spp = 0;                                             // of the job, after every setting
  std::vector<int> prefix_samples;  // non-empty: one render gives an image at each count
  bool common_reference = false;    // the --reference render
  std::string refusal;              // non-empty: the engine cannot take the scene (why)
};

// `inputs`: per engine, the scene it renders; `refusals`: per engine, why it cannot take it. Throws
// Error for a bad sweep, reference or value (every value is checked as a job would check it).
std::vector<PlannedRender> make_plan(const CompareOptions& options,
                                     const std::map<std::string, std::string>& refusals,
                                     const std::map<std::string, std::filesystem::path>& inputs);

// "a,b,,c" -> {"a", "b", "c"} (spaces trimmed).
std::vector<std::string> split_list(const std::string& text);

// Runs the comparison on every rank of `comm`; rank 0 writes the report. Returns the exit code.
// Throws Error (on every rank alike) for bad options.
int run_compare(const CompareOptions& options, MPI_Comm comm);

}  // namespace dispatcher
