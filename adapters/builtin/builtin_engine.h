// The built-in engine: a documented subset of POV-Ray's scene language (SUBSET.md), rendered
// by a path tracer (model "path") or by POV-Ray's own illumination model ("classic"). Any rectangle
// and any sample range render bit-identically to the same pixels of a full render, so the
// dispatcher may split images in both ways.
#pragma once

#include "adapters/builtin/render/integrator.h"
#include "adapters/builtin/render/world.h"
#include "adapters/engine.h"

#include <atomic>
#include <memory>
#include <set>
#include <string>
#include <vector>

namespace dispatcher::builtin {

// The [builtin] options of a job file.
const std::vector<OptionSpec>& options();

std::unique_ptr<Engine> make_engine();

class BuiltinEngine final : public Engine {
public:
  BuiltinEngine();
  ~BuiltinEngine() override;

  Capabilities capabilities(const EngineJob& job) const override;
  using Engine::prepare;
  void prepare(const EngineJob& job, const Resources& resources) override;
  Tile render(const Bucket& bucket) override;
  void cancel() override { cancel_ = true; }  // the rest of the tile is skipped
  std::vector<std::string> features() const override;
  std::vector<std::string> notes() const override;
  // "caustic_map": the caustic photon map of the first frame (path model; empty when the
  // scene has no caustic).
  static constexpr const char* kCausticMap = "caustic_map";
  std::vector<std::string> resource_names(const EngineJob& job) const override;
  std::vector<std::uint8_t> build_resource(const std::string& name, const EngineJob& job) override;
  // What the parser reads for every frame of the job, but for POV-Ray's include library.
  std::vector<std::filesystem::path> scene_files(const EngineJob& job) override;

  // The clock value POV-Ray scenes see for `frame` of the job: 0 at the first frame, 1 at
  // the last (0 when there is one frame).
  double clock_for(int frame) const { return clock_of(job_.frames, frame); }
  static double clock_of(const std::vector<int>& frames, int frame);
  // frame_number as POV-Ray gives it: the frame in an animation, 0 for a still image (which
  // POV-Ray renders without animation options, whatever the job calls its frame).
  static int frame_number_of(const std::vector<int>& frames, int frame) {
    return frames.size() > 1 ? frame : 0;
  }
  int max_depth() const { return max_depth_; }
  bool classic() const { return classic_; }

private:
  std::atomic<bool> cancel_{false};
  void load_frame(int frame);
  // The path model's integrator for world_, with `given` as its photon map (or its own).
  void make_integrator(std::unique_ptr<PhotonMap> given);
  int render_threads() const;

  // Throws Error "out of memory (limit ...)" when the frame's world and photon map would take
  // more than the job's memory limit (World::bytes_for, and the map's bytes).
  void check_memory(const World::Bytes& need, std::uint64_t photon_bytes) const;

  EngineJob job_;
  bool prepared_ = false;
  std::string refusal_;  // why every bucket fails: the scene exceeds the memory limit
  int option_max_depth_ = 8;
  bool classic_ = false;         // [builtin] model = "classic"
  int max_depth_ = 8;            // option, capped by the scene's max_trace_level
  int frame_ = 0;                // the frame world_ was built for
  TransportSettings transport_;  // path model: [builtin] photons, photon_radius, clamp
  std::unique_ptr<World> world_;
  std::unique_ptr<PathIntegrator> integrator_;            // path model; reads world_
  const std::vector<std::uint8_t>* given_map_ = nullptr;  // during prepare: the shared map
  std::set<std::string> features_;
  std::set<std::string> notes_;
};

}  // namespace dispatcher::builtin
