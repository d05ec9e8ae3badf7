#include "adapters/blender/blender_engine.h"

#include "adapters/blender/blender_border.h"
#include "adapters/blender/blender_process.h"
#include "adapters/blender/exr_tile.h"
#include "adapters/process/process.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <chrono>
#include <cstdlib>

namespace dispatcher::blender {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

double now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::string option_string(const EngineJob& job, const std::string& key) {
  auto it = job.options.values.find(key);
  if (it == job.options.values.end()) return {};
  auto* s = std::get_if<std::string>(&it->second);
  return s ? *s : std::string();
}

int option_samples(const EngineJob& job) {
  auto it = job.options.values.find("samples");
  if (it == job.options.values.end()) return 0;
  auto* v = std::get_if<long long>(&it->second);
  return v ? int(*v) : 0;
}

}  // namespace

const std::vector<OptionSpec>& options() {
  using T = OptionSpec::Type;
  static const std::vector<OptionSpec> specs = {
      {"samples",
       T::Int,
       "Cycles samples per pixel (0: the job's spp); a count other than spp rules out "
       "bucket = \"samples\"",
       OptionValue{0LL},
       0,
       1 << 24,
       {}},
      {"scene",
       T::String,
       "scene of the .blend to render (empty: the file's active scene)",
       OptionValue{std::string()},
       -1e300,
       1e300,
       {}},
      {"camera",
       T::String,
       "camera object to render through (empty: the scene's camera)",
       OptionValue{std::string()},
       -1e300,
       1e300,
       {}},
      {"view_layer",
       T::String,
       "view layer to render (empty: the first one that renders)",
       OptionValue{std::string()},
       -1e300,
       1e300,
       {}},
      {"device",
       T::String,
       "Cycles render device (CPU only in this build)",
       OptionValue{std::string("CPU")},
       -1e300,
       1e300,
       {"CPU"}},
      {"color_management",
       T::String,
       "PNG/TIFF through the .blend's view transform, look, exposure and gamma (scene), or "
       "the linear frame sRGB-encoded as the other engines write it (srgb)",
       OptionValue{std::string("scene")},
       -1e300,
       1e300,
       {"scene", "srgb"}},
  };
  return specs;
}

std::unique_ptr<Engine> make_engine() { return std::make_unique<BlenderEngine>(); }

void check_installed() {
  if (find_on_path("blender").empty())
    throw Error(
        "engine 'blender': the 'blender' program was not found on PATH (install "
        "Blender 3.x, or add its directory to PATH)");
}

fs::path worker_script() {
  std::vector<fs::path> candidates;
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  // An installed (or moved) tree: <prefix>/bin/dispatcher and <prefix>/share/dispatcher/.
  if (!ec)
    candidates.push_back(exe.parent_path().parent_path() / "share/dispatcher/blender_worker.py");
  candidates.push_back(DISPATCHER_BLENDER_WORKER_SOURCE);
  candidates.push_back(DISPATCHER_BLENDER_WORKER_INSTALLED);
  for (auto& c : candidates)
    if (fs::is_regular_file(c)) return c;
  return {};
}

BlenderEngine::BlenderEngine() = default;

BlenderEngine::~BlenderEngine() {
  blender_.reset();  // asks it to quit, before its directory goes
  if (!scratch_.empty()) {
    std::error_code ec;
    fs::remove_all(scratch_, ec);
  }
}

Capabilities BlenderEngine::capabilities(const EngineJob& job) const {
  Capabilities c;
  const int samples = option_samples(job);
  // Sample ranges split the job's spp; a different Cycles count cannot be split the same way.
  c.sample_ranges = samples == 0 || samples == job.spp;
  c.block_grid = 0;  // border renders match the full frame at any pixel edge
  c.channels = 4;    // RGBA, as Blender's own EXR
  return c;
}

fs::path BlenderEngine::scratch() {
  if (scratch_.empty()) {
    std::string tmpl = (fs::temp_directory_path() / "dispatcher-blender-XXXXXX").string();
    if (!mkdtemp(tmpl.data()))
      throw Error("blender: cannot make a temporary directory in " +
                  fs::temp_directory_path().string());
    scratch_ = fs::absolute(tmpl);
  }
  return scratch_;
}

pid_t BlenderEngine::blender_pid() const { return blender_ ? blender_->pid() : -1; }

void BlenderEngine::prepare(const EngineJob& job, const Resources&) {
  if (job.frames.empty()) throw FatalError("blender: the job has no frames");
  job_ = job;
  scene_ = option_string(job, "scene");
  camera_ = option_string(job, "camera");
  view_layer_ = option_string(job, "view_layer");
  samples_ = option_samples(job);
  notes_.clear();
  start();
}

namespace {
std::string launch_key(const EngineJob& job) {
  return fs::absolute(job.scene).string() + "\n" + std::to_string(job.threads) + "\n" +
         (job.trust_scene ? "trusted" : "untrusted") + "\n" + std::to_string(job.memory_limit);
}
}  // namespace

void BlenderEngine::launch(const EngineJob& job) {
  blender_.reset();
  set_up_ = false;
  fs::path script = worker_script();
  if (script.empty())
    throw Error(
        "blender: the worker script blender_worker.py was not found (looked in "
        "share/dispatcher/ beside the binary, " DISPATCHER_BLENDER_WORKER_INSTALLED
        " and " DISPATCHER_BLENDER_WORKER_SOURCE ")");
  // Absolute: Blender resolves a relative path against $PWD, which need not be our directory.
  Launch launch{fs::absolute(job.scene), script,          scratch(), job.threads,
                job.trust_scene,         job.memory_limit};
  blender_ = std::make_unique<BlenderProcess>(launch);
  launched_ = launch_key(job);
  ++starts_;
}

void BlenderEngine::start_early(const EngineJob& job) {
  if (blender_) return;
  try {  // Blender loads the file while the dispatcher reads the scene's defaults
    launch(job);
  } catch (const Error&) {
    blender_.reset();  // prepare or scene_defaults starts one and reports why it cannot
  }
}

void BlenderEngine::start() {
  // The Blender started early (or for scene_defaults) when it was started for this job; one
  // that died loading the file tells why in the request below.
  if (!blender_ || set_up_ || launched_ != launch_key(job_)) launch(job_);
  set_up_ = true;
  fs::path warmup = scratch_ / "warmup.exr";
  json setup = {{"op", "setup"},
                {"scene", scene_},
                {"camera", camera_},
                {"view_layer", view_layer_},
                {"width", job_.width},
                {"height", job_.height},
                {"device", option_string(job_, "device")},
                // 0 keeps the .blend's own seed; Cycles takes a non-negative int.
                {"seed", job_.seed ? json(job_.seed & 0x7fffffff) : json(nullptr)},
                {"warmup_frame", job_.frames.front()},
                {"warmup_output", warmup.string()}};
  json answer;
  try {
    answer = blender_->request(setup);
  } catch (const Error& e) {
    blender_.reset();
    throw Error(job_.scene.string() + ": " + e.what());
  }
  std::error_code ec;
  fs::remove(warmup, ec);
  if (answer.contains("error")) {
    blender_.reset();
    throw Error(job_.scene.string() + ": " + answer["error"].get<std::string>());
  }
  if (notes_.empty())
    for (auto& n : answer.value("notes", json::array())) notes_.push_back(n.get<std::string>());
}

// One Blender per rank renders every bucket, but each costs Cycles a render set-up of its own
// (scene sync, kernels, 15-18 ms and more on a larger scene): about 6 tiles per worker (12 on
// two workers rendered as fast as 4, and 1 took 1.7x as long), measured with
// scripts/bench-defaults (README, "Default buckets").
DispatchDefaults BlenderEngine::dispatch_defaults(const EngineJob& job, int workers) const {
  DispatchDefaults d;
  const int buckets = 6 * std::max(1, workers);
  d.bucket_size = tile_edge_for(job.width, job.height, buckets, 16, 32);
  d.prefetch = 2;
  d.rule = fmt::format("about 6 tiles per worker ({} a frame), at least 32 px", buckets);
  return d;
}

Tile BlenderEngine::render(const Bucket& bucket) {
  if (blender_ && !blender_->running()) {  // died between buckets
    last_death_ = "blender exited while idle: " + blender_->what_blender_said();
    ++deaths_;
    blender_.reset();
  }
  if (!blender_) {
    if (deaths_ >= 2)
      throw FatalError("blender died twice on this rank; not starting it a third time (last: " +
                       last_death_ + ")");
    try {
      start();
    } catch (const Error& e) {
      throw FatalError(std::string("blender could not be started again: ") + e.what());
    }
  }

  // Samples: the bucket's range, or all of a [blender] samples count other than spp.
  int begin = bucket.sample_begin, end = bucket.sample_end;
  const bool all_samples = begin == 0 && end == job_.spp;
  if (samples_ > 0 && all_samples) end = samples_;
  const Rect& r = bucket.rect;
  const bool whole = all_samples && r == Rect{0, 0, job_.width, job_.height};
  const Border border = border_for(r, job_.width, job_.height);
  const fs::path tile = scratch_ / "tile.exr";
  std::error_code ec;
  fs::remove(tile, ec);  // never read a tile of an earlier bucket
  json req = {{"op", "render"},
              {"frame", bucket.frame},
              {"x0", r.x0},
              {"y0", r.y0},
              {"x1", r.x1},
              {"y1", r.y1},
              {"border", {border.min_x, border.max_x, border.min_y, border.max_y}},
              {"sample_begin", begin},
              {"sample_end", end},
              {"whole", whole},
              {"output", tile.string()}};

  const double t0 = now();
  blender_->forget_output();  // its logs then speak of this bucket only
  json answer;
  try {
    answer = blender_->request(req, job_.bucket_timeout);
  } catch (const BlenderTimeout&) {
    blender_.reset();  // killed already; the next bucket starts a new one
    throw;
  } catch (const BlenderGone& e) {
    blender_.reset();
    last_death_ = e.what();
    ++deaths_;
    throw Error(std::string(e.what()) +
                (deaths_ < 2 ? " (a new Blender takes the next bucket)" : ""));
  }
  if (answer.contains("error")) throw Error("blender: " + answer["error"].get<std::string>());

  Tile t;
  t.bucket = bucket;
  t.channels = 4;
  t.encoding = Encoding::Linear;
  t.pixels = read_rgba_tile(tile, r.width(), r.height());
  t.seconds = now() - t0;
  fs::remove(tile, ec);
  return t;
}

std::vector<fs::path> BlenderEngine::scene_files(const EngineJob& job) {
  if (!blender_ || set_up_ || launched_ != launch_key(job)) launch(job);
  json answer;
  try {
    answer = blender_->request({{"op", "files"}});
  } catch (const Error& e) {
    blender_.reset();
    throw Error(job.scene.string() + ": " + e.what());
  }
  if (answer.contains("error"))
    throw Error(job.scene.string() + ": " + answer["error"].get<std::string>());
  std::vector<fs::path> files;
  for (const auto& f : answer["files"]) files.emplace_back(f.get<std::string>());
  return files;
}

SceneDefaults BlenderEngine::scene_defaults(const EngineJob& job, bool prepare_follows) {
  if (!blender_ || set_up_ || launched_ != launch_key(job)) launch(job);
  json answer;
  try {
    answer = blender_->request({{"op", "info"},
                                {"scene", option_string(job, "scene")},
                                {"camera", option_string(job, "camera")},
                                {"view_layer", option_string(job, "view_layer")}});
  } catch (const Error& e) {
    blender_.reset();
    throw Error(job.scene.string() + ": " + e.what());
  }
  if (!prepare_follows) blender_.reset();  // rank 0 of several: it renders nothing
  if (answer.contains("error"))
    throw Error(job.scene.string() + ": " + answer["error"].get<std::string>());

  SceneDefaults d;
  const json& res = answer["resolution"];
  d.width = answer["width"].get<int>(), d.height = answer["height"].get<int>();
  const std::string size = fmt::format("render.resolution {}x{} at {} %", res[0].get<int>(),
                                       res[1].get<int>(), res[2].get<int>());
  d.property["width"] = d.property["height"] = size;
  if (*d.width < 1 || *d.height < 1)
    throw Error(fmt::format("{}: the .blend renders {}x{} pixels ({}); give --width and --height",
                            job.scene.string(), *d.width, *d.height, size));
  d.spp = std::max(1, answer["samples"].get<int>());
  d.property["spp"] = "cycles.samples";
  if (answer["color_depth"] == "16") {  // Blender writes 16-bit PNG and TIFF then
    d.bit_depth = 16;
    d.property["bit_depth"] = "image_settings.color_depth 16";
  }
  d.frame = answer["frame_current"].get<int>();
  d.property["frame"] = "frame_current";
  const int first = answer["frame_start"], last = answer["frame_end"];
  const int step = std::max(1, answer.value("frame_step", 1));
  for (int f = first; f <= last; f += step) d.frames.push_back(f);
  d.property["frames"] = fmt::format("frame_start {} to frame_end {}{}", first, last,
                                     step > 1 ? fmt::format(", step {}", step) : "");

  const std::string scene = answer["scene"], camera = answer["camera"];
  d.notes.push_back("blender: scene '" + scene + "', camera '" + camera + "'" +
                    (option_string(job, "camera").empty() ? " (the scene's)" : "") +
                    ", view layer '" + answer["view_layer"].get<std::string>() + "'" +
                    (option_string(job, "view_layer").empty() ? " (the first that renders)" : ""));
  const std::string mode = answer["color_mode"];
  if (mode == "BW")
    d.notes.push_back(
        "blender: the .blend writes grey images (image_settings.color_mode BW); "
        "the dispatcher writes colour (RGBA)");
  else if (mode == "RGB" && answer["film_transparent"].get<bool>())
    d.notes.push_back(
        "blender: the .blend writes RGB over black (image_settings.color_mode "
        "RGB, transparent film); the dispatcher writes RGBA");

  if (option_string(job, "color_management") == "srgb") return d;
  const json& c = answer["color"];
  const std::string where = c["override"].get<bool>() ? "image_settings" : "scene";
  if (c["curve_mapping"].get<bool>()) {
    d.display_refusal = where +
                        ".view_settings.use_curve_mapping is on, a curve that the "
                        "dispatcher cannot apply to PNG/TIFF output ([blender] color_management "
                        "= \"srgb\" writes plain sRGB instead)";
    return d;
  }
  if (c["config"].get<std::string>().empty()) {
    d.display_refusal =
        "Blender's OpenColorIO config (datafiles/colormanagement/config.ocio) "
        "was not found, so its view transform cannot be applied";
    return d;
  }
  d.display = DisplayTransform{c["config"],
                               c["display"],
                               c["view"],
                               c["look"] == "None" ? "" : c["look"],
                               c["exposure"].get<float>(),
                               c["gamma"].get<float>(),
                               answer["dither"].get<float>()};
  d.property["display"] = where + ".view_settings and display_settings";
  return d;
}

}  // namespace dispatcher::blender
