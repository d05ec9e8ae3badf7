// The Blender engine: one long-lived `blender` per rank, started in prepare with the job's
// .blend and our worker script (worker.py), fed bucket after bucket over a socket. Cycles keeps
// the synced scene between buckets (use_persistent_data), so a bucket costs its render time.
// Border renders of 32-bit float EXR tiles are bit-identical to the same pixels of Blender's own
// full-frame render; sample ranges use Cycles' sample_offset.
#pragma once

#include "adapters/engine.h"

#include <sys/types.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace dispatcher::blender {

// The [blender] options of a job file.
const std::vector<OptionSpec>& options();

std::unique_ptr<Engine> make_engine();

// Throws Error when `blender` is not on PATH (checked before any rank starts).
void check_installed();

// worker.py: beside the installed binary (share/dispatcher), else in the source tree.
std::filesystem::path worker_script();

class BlenderProcess;

class BlenderEngine final : public Engine {
public:
  BlenderEngine();
  ~BlenderEngine() override;

  Capabilities capabilities(const EngineJob& job) const override;
  using Engine::prepare;
  void prepare(const EngineJob& job, const Resources& resources) override;
  // The .blend and what Blender says it uses (bpy.utils.blend_paths), for staging.
  std::vector<std::filesystem::path> scene_files(const EngineJob& job) override;
  Tile render(const Bucket& bucket) override;
  std::vector<std::string> notes() const override { return notes_; }
  void start_early(const EngineJob& job) override;
  SceneDefaults scene_defaults(const EngineJob& job, bool prepare_follows) override;
  int starts() const override { return starts_; }
  DispatchDefaults dispatch_defaults(const EngineJob& job, int workers) const override;

  // The running Blender's process id, or -1 (for tests that make it crash or hang).
  pid_t blender_pid() const;

private:
  void launch(const EngineJob& job);  // a fresh Blender with the file loaded (throws Error)
  void start();  // a Blender set up for the job: the one launched early, or a fresh one
  std::filesystem::path scratch();  // this engine's private directory, made on first use

  EngineJob job_;
  std::string scene_, camera_, view_layer_;
  int samples_ = 0;  // [blender] samples; 0: the job's spp
  std::unique_ptr<BlenderProcess> blender_;
  bool set_up_ = false;   // blender_ has had its setup request
  std::string launched_;  // what blender_ was started with (file, threads, trust)
  std::filesystem::path scratch_;
  std::vector<std::string> notes_;
  int starts_ = 0;
  int deaths_ = 0;  // Blenders that died while rendering (timeouts not counted)
  std::string last_death_;
};

}  // namespace dispatcher::blender
