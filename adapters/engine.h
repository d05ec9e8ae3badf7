// The Engine interface: what every renderer (built-in, POV-Ray, Blender) offers the dispatcher.
// Engines know nothing of MPI: they are prepared once per rank and then render buckets.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace dispatcher {

// A user-facing error: the message says what was wrong and where (file:line, key, value).
class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

// An error that retrying cannot cure (a parse error in the scene): the job stops at once.
class FatalError : public Error {
public:
  using Error::Error;
};

// Pixel rectangle, top-left origin, half-open: [x0, x1) x [y0, y1).
struct Rect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
  long long area() const { return static_cast<long long>(width()) * height(); }
  bool operator==(const Rect&) const = default;
};

// One unit of work. Plain data: it crosses MPI as a fixed-size record.
struct Bucket {
  int id = 0;            // index in the partitioner's order; the film folds in this order
  int frame = 1;         // frame number (the scene's clock follows it)
  Rect rect;             // pixels
  int sample_begin = 0;  // sample range [sample_begin, sample_end) of every pixel
  int sample_end = 1;
  int samples() const { return sample_end - sample_begin; }
  bool operator==(const Bucket&) const = default;
};

// How a tile's values relate to the file: linear light (the film encodes it for PNG/TIFF), or
// already encoded by the engine for the output file (the film writes it as it is, which is how a
// merged frame can be bit-identical to the engine's own output).
enum class Encoding { Linear, Display };

// What an engine returns for a bucket: the mean of its samples per pixel, row-major over
// bucket.rect, plus counts for the report.
struct Tile {
  Bucket bucket;
  int channels = 3;
  Encoding encoding = Encoding::Linear;
  std::vector<float> pixels;  // rect.area() * channels
  double seconds = 0;         // wall time the engine spent on it
  long long bad_samples = 0;  // NaN/Inf samples dropped before they reached the film
};

// Engine-specific keys ([builtin], [povray], [blender] tables). Engines declare them; the job
// parser validates them generically, and --help prints them.
using OptionValue = std::variant<bool, long long, double, std::string, std::vector<std::string>>;

struct OptionSpec {
  // FloatOrOff: a number, or the string "off" (kept as the string "off").
  enum class Type { Bool, Int, Float, String, StringList, FloatOrOff };
  std::string key;
  Type type = Type::String;
  std::string help;
  OptionValue default_value;
  double min = -1e300, max = 1e300;    // for Int and Float
  std::vector<std::string> choices;    // for String, when not empty
};

struct OptionValues {
  std::map<std::string, OptionValue> values;
  bool get_bool(const std::string& key) const { return std::get<bool>(values.at(key)); }
  long long get_int(const std::string& key) const { return std::get<long long>(values.at(key)); }
  double get_float(const std::string& key) const { return std::get<double>(values.at(key)); }
  const std::string& get_string(const std::string& key) const {
    return std::get<std::string>(values.at(key));
  }
  const std::vector<std::string>& get_list(const std::string& key) const {
    return std::get<std::vector<std::string>>(values.at(key));
  }
};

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
  // Set on the ranks that will receive the engine's shared resource (see
  // Engine::shared_resource) after prepare: they need not build it themselves.
  bool shared_resource_follows = false;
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
  std::optional<int> width, height;    // pixels (Blender: resolution x percentage)
  std::optional<int> spp;
  std::optional<int> bit_depth;        // of PNG/TIFF output
  std::optional<int> frame;            // the scene's current frame
  std::vector<int> frames;             // its own range (frames = "scene"); empty: none
  std::optional<DisplayTransform> display;  // empty: linear values sRGB-encoded
  // Non-empty: why display-referred output cannot look as the scene says (the job then
  // refuses PNG and TIFF output; EXR is fine).
  std::string display_refusal;
  // Job key -> what in the file the value came from, e.g. "render.resolution_x 1920 at 50 %".
  std::map<std::string, std::string> property;
  std::vector<std::string> notes;      // shown once, by rank 0
};

class Engine {
public:
  virtual ~Engine() = default;
  // What the partitioner must respect for this job (may depend on the engine's options).
  virtual Capabilities capabilities(const EngineJob& job) const = 0;
  // Once per rank: read the scene, build what it needs. Throws Error on bad input.
  virtual void prepare(const EngineJob& job) = 0;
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
  // Called on every rank first: an engine that is slow to start may start now, for the
  // scene_defaults() or prepare() that follows. Never throws (those report any failure).
  virtual void start_early(const EngineJob&) {}
  // What the scene says about the job's defaulted keys (resolution, samples, frames, colour
  // management). Called on rank 0 before partitioning; the answer goes to every rank.
  // `prepare_follows`: this engine is prepared next on this rank (one process), so it may keep
  // what it started. Throws Error.
  virtual SceneDefaults scene_defaults(const EngineJob&, bool /*prepare_follows*/) { return {}; }
  // Engine processes started on this rank so far (external engines); 1 for in-process ones.
  virtual int starts() const { return 1; }
  // A read-only resource that every rank needs and that is cheaper to build once and send
  // than to build on every rank (Mitsuba's shared resources; the built-in engine's caustic
  // photon map, for the job's first frame). Rank 0 calls shared_resource() on an engine of
  // its own and broadcasts the bytes (empty: nothing to share); the other ranks, prepared
  // with EngineJob::shared_resource_follows, get them through adopt_shared_resource(), also
  // when empty: the engine then builds whatever it still needs itself. Throws Error.
  virtual std::vector<std::uint8_t> shared_resource(const EngineJob&) { return {}; }
  virtual void adopt_shared_resource(const std::vector<std::uint8_t>&) {}
};

// The registry: names, option specs, and construction.
const std::vector<std::string>& engine_names();
// Throws Error when the engine cannot run on this host (its program is not on PATH, say).
void check_engine_installed(const std::string& engine);
const std::vector<OptionSpec>& engine_options(const std::string& engine);
std::unique_ptr<Engine> make_engine(const std::string& engine);

}  // namespace dispatcher
