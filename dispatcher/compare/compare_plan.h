// The plan of `dispatcher compare`: which renders, of which engine, with which settings. The
// same on every rank (a pure function of the command line and the scene), so all ranks walk
// the same list of runs.
#pragma once

#include "dispatcher/run/job.h"

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace dispatcher {

struct CompareOptions {
  std::filesystem::path input;  // scene (.pov, .blend) or job file
  std::vector<std::string> engines;
  std::vector<std::string> sweeps;  // "ENGINE.KEY=V1,V2,..."
  std::string reference;            // "ENGINE:KEY=V,KEY=V" or empty
  double target_rmse = 1.0 / 255;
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

// "spp=16 antialias=0.3", or "defaults" when nothing was swept.
std::string shown_settings(const std::vector<std::pair<std::string, std::string>>& shown);

}  // namespace dispatcher
