// A render job: the scene, the frame, how it is cut into buckets, and the engine's own keys.
// It comes from a TOML job file, a scene path, and command-line options (which win).
#pragma once

#include "adapters/engine.h"
#include "dispatcher/core/suggest.h"
#include "dispatcher/run/schedule.h"

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace dispatcher {

enum class BucketKind { Tiles, Samples, Frames };
// Sending the scene's files to hosts that cannot read them (staging.h).
enum class StageMode { Auto, Always, Never };

struct Job {
  std::filesystem::path job_file;  // empty when rendering a scene directly
  std::filesystem::path scene;
  std::string engine;
  std::filesystem::path output;  // may hold a run of '#' for the frame number
  int width = 320, height = 240;
  std::vector<int> frames{1};
  bool frames_from_scene = false;  // frames = "scene": the engine reads the range from the scene
  BucketKind bucket = BucketKind::Tiles;
  int bucket_size = 0;  // 0: the default for the bucket kind
  int spp = 16;
  std::uint64_t seed = 0;
  int prefetch = 2;
  int threads = 0;            // per rank; 0: the cores of the host shared among its ranks
  int bit_depth = 8;          // 8 or 16 for PNG and TIFF; EXR is always 32-bit float
  int retries = 2;            // a failed bucket is tried again this many times
  double bucket_timeout = 0;  // seconds per bucket before the engine is killed (0: none)
  std::uint64_t engine_memory_limit = 0;  // bytes per engine process or scene (0: none)
  bool trust_scene = false;  // let a scene run its own scripts (Blender): user's decision
  bool report = true;
  double rank_timeout = 60;            // seconds without a word from a rank before it is lost
  int max_rank_failures = 3;           // failed buckets before a rank is blocklisted
  bool journal = true;                 // keep finished buckets on disk until the frame is written
  bool resume = false;                 // render only what the journal does not hold
  bool fresh = false;                  // discard an earlier run's journal
  StageMode stage = StageMode::Auto;   // auto: where a rank cannot read the scene
  std::vector<double> emulate_speeds;  // benchmarking: a relative speed per worker rank
  std::string serve_host;              // --serve: the live page's address (port < 0: not served)
  int serve_port = -1;
  double emulate_factor = 0;  // benchmarking: F itself (0: fitted to the cores)
  SchedulePolicy schedule = SchedulePolicy::Cost;
  std::filesystem::path costs_from;  // a report whose costs order the buckets (empty: this job's)
  OptionValues engine_options;       // the engine's table, complete with defaults
  // Where each top-level key the user gave was set: "job.toml:7:15", "command line (--spp)".
  std::map<std::string, std::string> set_at;
  // Keys the user left alone that the engine read from the scene file (scene_defaults.h), with
  // what the file says, e.g. "render.resolution_x 1920 at 50 %".
  std::map<std::string, std::string> from_scene;
  // Keys the user left alone that the engine chose (bucket_size, prefetch), with its rule.
  std::map<std::string, std::string> from_engine;
  // The scene's colour management for PNG/TIFF output (from the engine); none: sRGB.
  std::optional<DisplayTransform> display;

  bool is_set(const std::string& key) const { return set_at.count(key) > 0; }
  // "job.toml:7:15", "command line (--spp)", "scene.blend (cycles.samples)", "engine (RULE)"
  // or "default".
  std::string origin_of(const std::string& key) const;

  // The bucket size actually used for this job's bucket kind.
  int effective_bucket_size() const;
  // Several frames and no '#' in the output's name: append "_####" before the extension.
  void name_frames();
  // Output path for one frame ('#' runs replaced by the zero-padded frame number).
  std::filesystem::path output_for_frame(int frame) const;
  // Where the report and the maps go: beside the output.
  std::filesystem::path report_base() const;
  // The journal of finished buckets: beside the output.
  std::filesystem::path journal_path() const;
};

// One value as the user wrote it, with where it was written (for error messages).
struct Setting {
  std::string key;    // e.g. "bucket_size" or "builtin.max_depth"
  std::string value;  // as text (command line), or the TOML value re-printed
  std::string where;  // "job.toml:7:15" or "command line (--bucket-size)"
};

// Every top-level key: name, help text, default (for --help and the job parser).
struct KeyDoc {
  std::string key, value_name, help, default_text;
};
const std::vector<KeyDoc>& job_keys();

// Builds a job from an optional job file or scene (`input`) and command-line settings.
// Throws Error naming the file, line, key and what was expected.
Job load_job(const std::filesystem::path& input, const std::vector<Setting>& command_line);
// The same with the job file's text given (`input` names it in messages and is the base of
// its paths), or with no job file (`toml_text` null: `input` is the scene).
Job load_job_text(const std::filesystem::path& input, const std::string* toml_text,
                  const std::vector<Setting>& command_line);

// "1", "1-24", "1,5,9-12" -> frame numbers (sorted, no repeats). Throws Error.
std::vector<int> parse_frames(const std::string& text, const std::string& where);

std::string to_string(BucketKind kind);

// "[ADDR:]PORT" (ADDR defaults to 127.0.0.1; "[::1]:PORT" for IPv6) -> host and port (0: any
// free port). Throws Error saying what is wrong, prefixed by `where`.
std::pair<std::string, int> parse_serve_address(const std::string& text, const std::string& where);

// Checks before rendering that `path` can be written (format known, directory exists).
void check_output(const std::filesystem::path& path, const std::string& where);

}  // namespace dispatcher
