// The Engine interface: what every renderer (built-in, POV-Ray, Blender) offers the dispatcher.
// Engines know nothing of MPI: they are prepared once per rank and then render buckets.
#pragma once

#include "dispatcher/core/bucket.h"
#include "dispatcher/core/errors.h"
#include "dispatcher/core/options.h"

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace dispatcher {

// What the partitioner must respect for this engine.
struct Capabilities {
  bool sample_ranges = false;  // can render samples [a, b) of a pixel and match the full render
  int block_grid = 0;          // tile edges must lie on this grid (0: any edge)
  int channels = 3;
};

// Everything an engine needs to know about the job, the same on every rank.
struct EngineJob {
  std::filesystem::path scene;
  int width = 320, height = 240;
  int spp = 16;
  std::uint64_t seed = 0;
  int threads = 1;
  std::vector<int> frames{1};
  OptionValues options;  // the engine's own table, complete with defaults
  std::filesystem::path output;  // the job's output (pattern); engines match its format
  int bit_depth = 8;             // of PNG/TIFF output
  double bucket_timeout = 0;     // seconds an engine process may take per bucket (0: no limit)
  bool trust_scene = false;      // let scenes run their own scripts (Blender), the user's decision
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
  // The buckets this rank holds after the current one, in the order it will render them
  // (prefetch): an engine with start-up latency may begin on them early. Optional.
  virtual void upcoming(const std::vector<Bucket>&) {}
  // Features the scene switched on (for the report), e.g. "depth_of_field".
  virtual std::vector<std::string> features() const { return {}; }
  // Warnings for the user after prepare (e.g. "denoising turned off"): the master prints each
  // distinct one once, however many ranks report it.
  virtual std::vector<std::string> notes() const { return {}; }
  // The frames the scene itself says to render (the job's frames = "scene"). Called on one
  // rank, before prepare. Throws Error when the engine cannot tell.
  virtual std::vector<int> scene_frames(const EngineJob&) {
    throw Error("key 'frames': this engine cannot read a frame range from the scene; give one");
  }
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
