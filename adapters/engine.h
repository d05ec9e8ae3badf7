// The Engine interface: what every renderer (built-in, POV-Ray, Blender) offers the dispatcher.
// Engines know nothing of MPI: they are prepared once per rank and then render buckets.
#pragma once

#include "dispatcher/core/bucket.h"
#include "dispatcher/core/errors.h"
#include "dispatcher/core/options.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace dispatcher {

// What the partitioner must respect for this engine.
struct Capabilities {
  bool sample_ranges = false;  // can render samples [a, b) of a pixel and match the full render
  int block_grid = 0;          // tile edges must lie on this grid (0: any edge)
  int channels = 3;
  // Begins every bucket a rank holds at once (Engine::upcoming), so a queued bucket is already
  // being rendered: the schedule never takes one away to give it to an idle rank.
  bool starts_queued = false;
};

// Everything an engine needs to know about the job, the same on every rank.
struct EngineJob {
  std::filesystem::path scene;
  int width = 320, height = 240;
  int spp = 16;
  std::uint64_t seed = 0;
  int threads = 1;
  std::vector<int> frames{1};
  OptionValues options;          // the engine's own table, complete with defaults
  std::filesystem::path output;  // the job's output (pattern); engines match its format
  int bit_depth = 8;             // of PNG/TIFF output
  double bucket_timeout = 0;     // seconds an engine process may take per bucket (0: no limit)
  // Bytes each engine process may hold resident (POV-Ray, Blender), or the built-in engine's
  // scene (geometry, BVH, photon map) may take; over it a bucket fails "out of memory
  // (limit ...)". 0: no limit.
  std::uint64_t memory_limit = 0;
  bool trust_scene = false;  // let scenes run their own scripts (Blender), the user's decision
};

// Named read-only resources that every rank needs and that are cheaper to build once and send
// than to build on every rank (Mitsuba's shared resources: the built-in engine's caustic photon
// map). The dispatcher decides who builds them and how they travel; engines only build and
// consume them.
struct Resources {
  std::map<std::string, std::vector<std::uint8_t>> items;
  // The resource's bytes, or nullptr when the dispatcher has none (the engine builds its own).
  const std::vector<std::uint8_t>* find(const std::string& name) const {
    auto it = items.find(name);
    return it == items.end() ? nullptr : &it->second;
  }
};

// How a scene's linear frame becomes a display-referred image (PNG, TIFF): an OpenColorIO
// display/view transform with a look, exposure and gamma, as Blender's colour management
// applies them. EXR output stays linear.
struct DisplayTransform {
  std::string config;   // the OCIO config file (Blender's colormanagement/config.ocio)
  std::string display;  // display device, e.g. "sRGB"
  std::string view;     // view transform, e.g. "Filmic"
  std::string look;     // empty: none
  float exposure = 0;   // stops: linear values are scaled by 2^exposure before the view
  float gamma = 1;      // display values are raised to 1/gamma after the view
  float dither = 0;     // the scene's dither of 8-bit output, not applied (a note says so)
  bool operator==(const DisplayTransform&) const = default;
};

// What a scene file says about keys the job left at their defaults (Engine::scene_defaults).
struct SceneDefaults {
  std::optional<int> width, height;  // pixels (Blender: resolution x percentage)
  std::optional<int> spp;
  std::optional<int> bit_depth;             // of PNG/TIFF output
  std::optional<int> frame;                 // the scene's current frame
  std::vector<int> frames;                  // its own range (frames = "scene"); empty: none
  std::optional<DisplayTransform> display;  // empty: linear values sRGB-encoded
  // Non-empty: why display-referred output cannot look as the scene says (the job then
  // refuses PNG and TIFF output; EXR is fine).
  std::string display_refusal;
  // Job key -> what in the file the value came from, e.g. "render.resolution_x 1920 at 50 %".
  std::map<std::string, std::string> property;
  std::vector<std::string> notes;  // shown once, by rank 0
};

// The bucket size and prefetch an engine renders fastest with, for the job keys the user left
// alone (Engine::dispatch_defaults); 0: the dispatcher's own.
struct DispatchDefaults {
  int bucket_size = 0;  // tile edge in pixels
  int prefetch = 0;     // buckets a worker holds
  std::string rule;     // how they were chosen, for the report and the console
};

// The edge of square tiles that cut a width x height frame into about `buckets` of them: a
// multiple of `step`, at least `least` (Engine::dispatch_defaults).
inline int tile_edge_for(int width, int height, int buckets, int step, int least) {
  int edge = int(std::ceil(std::sqrt(double(width) * height / std::max(1, buckets))));
  edge = (edge + step - 1) / step * step;
  return std::max(edge, least);
}

class Engine {
public:
  virtual ~Engine() = default;
  // What the partitioner must respect for this job (may depend on the engine's options).
  virtual Capabilities capabilities(const EngineJob& job) const = 0;
  // The resources this engine can build for the job (names), for the dispatcher to build once
  // and hand to every rank's prepare.
  virtual std::vector<std::string> resource_names(const EngineJob&) const { return {}; }
  // Builds one of them (empty bytes: the job needs none of it). Throws Error.
  virtual std::vector<std::uint8_t> build_resource(const std::string& name, const EngineJob&) {
    throw Error("engine has no resource '" + name + "'");
  }
  // Once per rank: read the scene, build what it needs (taking what `resources` holds instead
  // of building it). Throws Error on bad input.
  virtual void prepare(const EngineJob& job, const Resources& resources) = 0;
  void prepare(const EngineJob& job) { prepare(job, Resources{}); }
  // Many times per rank. Throws Error when the bucket cannot be rendered (FatalError when
  // no retry can help).
  virtual Tile render(const Bucket& bucket) = 0;
  // Called from another thread while render() runs: the master no longer wants this bucket
  // (another rank's copy came first, or the job is over). render() may then end soon by
  // throwing Cancelled; an engine for which stopping costs more than finishing (Blender: a
  // new process and scene load) lets it finish, as the default does. Cleared when the next
  // render() starts.
  virtual void cancel() {}
  // The buckets this rank holds after the current one, in the order it will render them
  // (prefetch): an engine with start-up latency may begin on them early. Optional. Called
  // before render() and again, from another thread, while it runs, when more buckets arrive.
  virtual void upcoming(const std::vector<Bucket>&) {}
  // Features the scene switched on (for the report), e.g. "depth_of_field".
  virtual std::vector<std::string> features() const { return {}; }
  // Warnings for the user after prepare (e.g. "denoising turned off"): the master prints each
  // distinct one once, however many ranks report it.
  virtual std::vector<std::string> notes() const { return {}; }
  // Called first on every rank that renders: an engine that is slow to start may start now, for
  // the scene_defaults() or prepare() that follows. Never throws (those report any failure).
  virtual void start_early(const EngineJob&) {}
  // What the scene says about the job's defaulted keys (resolution, samples, frames, colour
  // management). Called on the first worker (rank 1; rank 0 when alone) before partitioning;
  // the answer goes to every rank.
  // `prepare_follows`: this engine is prepared next on this rank (one process), so it may keep
  // what it started. Throws Error.
  virtual SceneDefaults scene_defaults(const EngineJob&, bool /*prepare_follows*/) { return {}; }
  // Every file the scene reads (absolute paths: the scene, its includes, images, libraries),
  // for staging it on hosts that cannot see it. Files every installation of the engine has
  // (POV-Ray's include library) are left out. Called on rank 0 only. Throws Error.
  virtual std::vector<std::filesystem::path> scene_files(const EngineJob& job) {
    return {std::filesystem::absolute(job.scene)};
  }
  // Tiles and prefetch when the user gives neither (measured per engine: README, "Default
  // buckets"), for `workers` rendering ranks. A function of the job and the rank count alone,
  // so that every rank cuts the frame alike.
  virtual DispatchDefaults dispatch_defaults(const EngineJob&, int /*workers*/) const { return {}; }
  // Engine processes started on this rank so far (external engines); 1 for in-process ones.
  virtual int starts() const { return 1; }
};

// The registry: names, option specs, and construction.
const std::vector<std::string>& engine_names();
// Throws Error when the engine cannot run on this host (its program is not on PATH, say).
void check_engine_installed(const std::string& engine);
const std::vector<OptionSpec>& engine_options(const std::string& engine);
std::unique_ptr<Engine> make_engine(const std::string& engine);

}  // namespace dispatcher
