#include "adapters/builtin/builtin_engine.h"

#include "adapters/builtin/render/classic.h"
#include "adapters/builtin/render/integrator.h"
#include "adapters/builtin/render/tile_renderer.h"
#include "adapters/builtin/render/world.h"
#include "adapters/builtin/sdl/parser.h"
#include "dispatcher/core/files.h"
#include "dispatcher/core/memory.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

namespace dispatcher::builtin {

namespace {
// The scene would not fit in the job's memory limit: the bucket fails (and is retried), as an
// engine process killed for its memory fails it.
class OutOfMemory : public Error {
public:
  using Error::Error;
};
}  // namespace

const std::vector<OptionSpec>& options() {
  static const std::vector<OptionSpec> specs = {
      {"max_depth",
       OptionSpec::Type::Int,
       "maximum number of surface interactions per path (1: direct light only); the scene's "
       "global_settings max_trace_level lowers it further (path model only)",
       OptionValue{8LL},
       1,
       1000,
       {}},
      {"model",
       OptionSpec::Type::String,
       "illumination model: 'path' (physically based path tracing) or 'classic' (POV-Ray's own "
       "illumination, no global illumination; with spp = 1 it matches povray -A pixel for pixel)",
       OptionValue{std::string("path")},
       -1e300,
       1e300,
       {"path", "classic"}},
      {"photons",
       OptionSpec::Type::Int,
       "photons shot for the caustic map (path model); 0: no caustics. The map is built only "
       "when a mirror or refracting object can be lit by a light",
       OptionValue{200000LL},
       0,
       100000000,
       {}},
      {"photon_radius",
       OptionSpec::Type::Float,
       "largest radius within which caustic photons are gathered (the nearest 50), in scene "
       "units; 0: 1/50 of the photons' spread",
       OptionValue{0.0},
       0,
       1e30,
       {}},
      {"clamp",
       OptionSpec::Type::FloatOrOff,
       "firefly clamp: no sample's radiance brighter than this in its largest channel "
       "(biased, darkens highlights), or \"off\"",
       OptionValue{std::string("off")},
       1e-6,
       1e30,
       {}},
      {"pixel_filter",
       OptionSpec::Type::Float,
       "the pixel filter: 0 is the box filter (samples uniform in the pixel), W > 0 Cycles' "
       "Blackman-Harris filter of width W (its default 1.5; the window reaches W pixels either "
       "side of the pixel's centre), importance sampled (path model only)",
       OptionValue{0.0},
       0,
       16,
       {}},
  };
  return specs;
}

std::unique_ptr<Engine> make_engine() { return std::make_unique<BuiltinEngine>(); }

BuiltinEngine::BuiltinEngine() = default;
BuiltinEngine::~BuiltinEngine() = default;

Capabilities BuiltinEngine::capabilities(const EngineJob&) const {
  Capabilities c;
  c.sample_ranges = true;
  c.block_grid = 0;
  c.channels = 3;
  return c;
}

double BuiltinEngine::clock_of(const std::vector<int>& frames, int frame) {
  if (frames.empty()) return 0;
  const auto [lo, hi] = std::minmax_element(frames.begin(), frames.end());
  if (*hi == *lo) return 0;
  return static_cast<double>(frame - *lo) / (*hi - *lo);
}

std::vector<std::filesystem::path> BuiltinEngine::scene_files(const EngineJob& job) {
  namespace fs = std::filesystem;
  std::set<fs::path> files;
  for (int frame : job.frames) {  // a scene may #include by clock or frame_number
    Parser parser;
    parser.set_clock(clock_of(job.frames, frame));
    parser.set_frame_number(frame_number_of(job.frames, frame));
    parser.set_image_size(job.width, job.height);
    parser.parse_file(job.scene);
    for (const fs::path& f : parser.files_read()) {
      const fs::path file = fs::absolute(f).lexically_normal();
      const bool library = std::any_of(parser.include_paths.begin(), parser.include_paths.end(),
                                       [&](const fs::path& dir) { return is_within(file, dir); });
      if (!library) files.insert(file);
    }
  }
  return {files.begin(), files.end()};
}

void BuiltinEngine::prepare(const EngineJob& job, const Resources& resources) {
  if (job.width <= 0 || job.height <= 0) {
    throw FatalError(
        fmt::format("builtin: the image size must be positive, got {}x{}", job.width, job.height));
  }
  if (job.frames.empty()) throw FatalError("builtin: the job has no frames");
  job_ = job;
  option_max_depth_ = 8;
  if (auto it = job.options.values.find("max_depth"); it != job.options.values.end()) {
    if (const auto* v = std::get_if<long long>(&it->second)) {
      option_max_depth_ = static_cast<int>(std::clamp<long long>(*v, 1, 1000));
    }
  }
  classic_ = false;
  if (auto it = job.options.values.find("model"); it != job.options.values.end()) {
    if (const auto* v = std::get_if<std::string>(&it->second)) {
      if (*v != "path" && *v != "classic") {
        throw FatalError("builtin: key 'model': expected 'path' or 'classic', got '" + *v + "'");
      }
      classic_ = *v == "classic";
    }
  }
  transport_ = TransportSettings{};
  transport_.seed = job.seed;
  transport_.threads = render_threads();
  if (auto it = job.options.values.find("photons"); it != job.options.values.end()) {
    const auto* v = std::get_if<long long>(&it->second);
    if (!v || *v < 0) {
      throw FatalError(fmt::format("builtin: key 'photons': expected a count of 0 or more{}",
                                   v ? fmt::format(", got {}", *v) : ""));
    }
    transport_.photons = *v;
  }
  if (auto it = job.options.values.find("photon_radius"); it != job.options.values.end()) {
    const double* v = std::get_if<double>(&it->second);
    if (!v || !(*v >= 0) || !std::isfinite(*v)) {
      throw FatalError(
          fmt::format("builtin: key 'photon_radius': expected 0 (automatic) or a positive radius{}",
                      v ? fmt::format(", got {}", *v) : ""));
    }
    transport_.photon_radius = *v;
  }
  if (auto it = job.options.values.find("clamp"); it != job.options.values.end()) {
    const auto* s = std::get_if<std::string>(&it->second);
    const double* v = std::get_if<double>(&it->second);
    if (s && *s == "off") {
      transport_.clamp = 0;
    } else if (v && *v > 0 && std::isfinite(*v)) {
      transport_.clamp = *v;
    } else {
      throw FatalError(
          fmt::format("builtin: key 'clamp': expected \"off\" or a positive radiance, got {}",
                      s   ? fmt::format("'{}'", *s)
                      : v ? fmt::format("{}", *v)
                          : std::string("another type")));
    }
  }
  if (auto it = job.options.values.find("pixel_filter"); it != job.options.values.end()) {
    const double* v = std::get_if<double>(&it->second);
    if (!v || !(*v >= 0 && *v <= 16)) {
      throw FatalError(fmt::format(
          "builtin: key 'pixel_filter': expected 0 (box) or a width in pixels up to 16{}",
          v ? fmt::format(", got {}", *v) : ""));
    }
    transport_.pixel_filter = *v;
  }
  features_.clear();
  notes_.clear();
  integrator_.reset();
  world_.reset();
  prepared_ = false;
  refusal_.clear();
  // The first frame's caustic map, when the dispatcher built it once for every rank.
  const std::vector<std::uint8_t>* shared = resources.find(kCausticMap);
  given_map_ = shared && !shared->empty() ? shared : nullptr;
  try {
    load_frame(*std::min_element(job.frames.begin(), job.frames.end()));
  } catch (const OutOfMemory& e) {
    refusal_ = e.what();  // not a bad scene: its buckets fail, and the retries say so
  }
  given_map_ = nullptr;
  prepared_ = true;
}

void BuiltinEngine::check_memory(const World::Bytes& need, std::uint64_t photon_bytes) const {
  const std::uint64_t total = need.geometry + need.bvh + photon_bytes;
  if (job_.memory_limit == 0 || total <= job_.memory_limit) return;
  throw OutOfMemory(
      fmt::format("builtin: {}: the scene needs {} (geometry {}, BVH {}, photon map {})",
                  out_of_memory(job_.memory_limit), format_bytes(total),
                  format_bytes(need.geometry), format_bytes(need.bvh), format_bytes(photon_bytes)));
}

void BuiltinEngine::load_frame(int frame) {
  Parser parser;
  parser.set_clock(clock_for(frame));
  parser.set_frame_number(frame_number_of(job_.frames, frame));
  parser.set_image_size(job_.width, job_.height);
  std::unique_ptr<World> world;
  World::Bytes need;
  try {
    const Scene scene = parser.parse_file(job_.scene);
    for (const LightSpec& l : scene.lights) {
      if (l.parallel && (!classic_ || l.area || l.spotlight)) {
        throw Error(l.parallel_at.prefix() + "a 'parallel' " +
                    (l.area        ? "area light"
                     : l.spotlight ? "spotlight"
                                   : "light") +
                    (classic_ ? " is outside the built-in engine's subset (try --engine povray)"
                              : " is outside the path model (model = \"classic\" renders it; "
                                "or try --engine povray)"));
      }
      if (classic_ && l.area && l.area_illumination && (l.size1 > 1 || l.size2 > 1)) {
        throw Error(l.area_illumination_at.prefix() +
                    "'area_illumination' on an area light of more than one point is outside the "
                    "classic model (model = \"path\" renders it; or try --engine povray)");
      }
    }
    if (scene.wrote) {
      notes_.insert("builtin: " + scene.wrote->prefix() +
                    "what the scene #writes is discarded: the engine writes no files for a scene");
    }
    if (scene.globals.radiosity) {
      notes_.insert(
          "builtin: " + scene.globals.radiosity->prefix() +
          "the scene's radiosity block is rendered as the path model's global illumination" +
          (classic_ ? ", not with the classic model, which has none" : ""));
      classic_ = false;
    }
    need = World::bytes_for(scene);
    check_memory(need, 0);  // before the world is built
    world = std::make_unique<World>(scene, job_.width, job_.height);
    // What POV-Ray draws from its own random tables is drawn from ours: alike, not the same.
    if (!world->own_noise().empty()) {
      std::string names;
      for (const std::string& n : world->own_noise()) names += (names.empty() ? "" : ", ") + n;
      notes_.insert("builtin: the scene's noise patterns (" + names +
                    ") use the engine's own noise, not POV-Ray's: they look alike but are not "
                    "the same image as povray's");
    }
    if (scene.rand) {
      notes_.insert("builtin: " + scene.rand->prefix() +
                    "rand() is the engine's own generator, not POV-Ray's: what the scene places "
                    "at random lands elsewhere than in povray's image");
    }
    if (scene.camera.aperture > 0 && scene.camera.blur_samples > 0) {
      notes_.insert(
          "builtin: the camera's blur_samples is ignored; every one of the job's spp "
          "samples takes its own lens sample");
    }
  } catch (const FatalError&) {
    throw;
  } catch (const OutOfMemory&) {
    throw;
  } catch (const Error& e) {
    throw FatalError(e.what());  // a bad scene stays bad on every retry
  }
  if (!classic_ && job_.memory_limit > 0) {
    // The photon map: the photons shot store at most one each; a map received holds as many
    // as its bytes (PhotonMap::bytes_for). Checked before this frame replaces the last one,
    // which stays whole when the check fails.
    std::uint64_t photons = 0;
    if (given_map_)
      photons = PhotonMap::bytes_for(given_map_->size() / sizeof(Photon));
    else if (transport_.photons > 0 && scene_has_caustics(*world))
      photons = PhotonMap::bytes_for(static_cast<std::uint64_t>(transport_.photons));
    check_memory(need, photons);
  }
  max_depth_ = option_max_depth_;
  if (world->max_trace_level() > 0) max_depth_ = std::min(max_depth_, world->max_trace_level());
  if (classic_) max_depth_ = classic_trace_level(*world);  // POV-Ray's rule, not the option
  for (const std::string& f : world->features()) features_.insert(f);
  integrator_.reset();
  world_ = std::move(world);
  frame_ = frame;
  if (!classic_) {
    make_integrator(given_map_ ? std::make_unique<PhotonMap>(PhotonMap::from_bytes(*given_map_))
                               : nullptr);
    if constexpr (!kFullTransport) {
      notes_.insert(
          "builtin: this build has the stripped path model (BUILTIN_FULL_TRANSPORT=OFF): "
          "no lens, area-light points, transparency, emitter sampling, caustics or clamp");
    }
  }
  if (!classic_) {
    std::string unmodelled;
    for (const char* f :
         {"metallic", "fresnel_reflection", "variable_reflection", "reflection_exponent",
          "caustics", "interior_fade", "normal_patterns", "layered_textures", "crand", "fog",
          "media", "irid", "interior_texture"}) {
      if (features_.count(f)) unmodelled += std::string(unmodelled.empty() ? "" : ", ") + f;
    }
    if (!unmodelled.empty()) {
      notes_.insert("builtin: the path model does not model " + unmodelled +
                    " (POV-Ray's classic terms); model = \"classic\" renders them");
    }
  }
  features_.insert(classic_ ? "model_classic" : "model_path");
}

void BuiltinEngine::make_integrator(std::unique_ptr<PhotonMap> given) {
  TransportSettings settings = transport_;
  settings.max_depth = max_depth_;
  const bool shared = given != nullptr;
  integrator_ = std::make_unique<PathIntegrator>(*world_, settings, std::move(given));
  for (const std::string& f : integrator_->features().names()) features_.insert(f);
  if (const PhotonMap* map = integrator_->photon_map()) {
    notes_.insert(
        fmt::format("builtin: caustic photon map of {} photons ({} shot), gather radius {:g}, {}",
                    map->size(), transport_.photons, map->radius(),
                    shared ? "built once on rank 0 and broadcast" : "built on every rank"));
  }
}

std::vector<std::string> BuiltinEngine::resource_names(const EngineJob&) const {
  return {kCausticMap};
}

std::vector<std::uint8_t> BuiltinEngine::build_resource(const std::string& name,
                                                        const EngineJob& job) {
  if (name != kCausticMap) throw Error("builtin: no resource '" + name + "'");
  // The same preparation as every rank's, on a scratch engine: the map is the same bits.
  BuiltinEngine builder;
  builder.prepare(job);
  const PhotonMap* map = builder.integrator_ ? builder.integrator_->photon_map() : nullptr;
  return map ? map->to_bytes() : std::vector<std::uint8_t>{};
}

Tile BuiltinEngine::render(const Bucket& bucket) {
  if (!prepared_) throw Error("builtin: render() before prepare()");
  if (!refusal_.empty()) throw Error(refusal_);
  const Rect& r = bucket.rect;
  if (r.x0 < 0 || r.y0 < 0 || r.x1 > job_.width || r.y1 > job_.height || r.x0 > r.x1 ||
      r.y0 > r.y1) {
    throw FatalError(
        fmt::format("builtin: bucket {} rectangle [{},{})x[{},{}) is not inside the {}x{} image",
                    bucket.id, r.x0, r.x1, r.y0, r.y1, job_.width, job_.height));
  }
  if (bucket.sample_begin < 0 || bucket.sample_end <= bucket.sample_begin) {
    throw FatalError(fmt::format("builtin: bucket {} has an empty sample range [{},{})", bucket.id,
                                 bucket.sample_begin, bucket.sample_end));
  }
  const auto start = std::chrono::steady_clock::now();
  cancel_ = false;
  if (bucket.frame != frame_) load_frame(bucket.frame);  // throws on a bad scene, as prepare
  const World& world = *world_;
  const std::uint64_t seed = job_.seed;
  const int depth = max_depth_;
  const int threads = render_threads();
  // A scene without gamma handling is written as traced (POV-Ray's rule): such tiles go to an
  // 8/16-bit file as they are, so the film's sRGB encoding cannot round them differently.
  const bool as_written =
      classic_ && !world.gamma_correction() && lower_extension(job_.output) != ".exr";
  Tile tile =
      classic_ ? render_tile(
                     bucket, threads,
                     [&](int x, int y, int s) {
                       return classic_sample(world, x, y, s, seed, depth, as_written);
                     },
                     &cancel_)
               : render_tile(
                     bucket, threads,
                     [&](int x, int y, int s) { return integrator_->sample(x, y, s); }, &cancel_);
  if (as_written) tile.encoding = Encoding::Display;
  tile.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return tile;
}

int BuiltinEngine::render_threads() const {
  // threads <= 0: every core of this host.
  return job_.threads > 0 ? job_.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

std::vector<std::string> BuiltinEngine::notes() const { return {notes_.begin(), notes_.end()}; }

std::vector<std::string> BuiltinEngine::features() const {
  std::vector<std::string> f(features_.begin(), features_.end());
  if (job_.frames.size() > 1) f.push_back("animation");
  return f;
}

}  // namespace dispatcher::builtin
