#include "dispatcher/run/job.h"

#include "dispatcher/core/files.h"
#include "dispatcher/core/memory.h"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

using Value = OptionValue;

// One value with where it came from; text values (command line) convert on demand.
struct Raw {
  std::string key;
  Value value;
  bool text = false;
  std::string where;
};

std::string show(const Value& v) {
  struct {
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(long long i) const { return std::to_string(i); }
    std::string operator()(double d) const {
      std::ostringstream s;
      s << d;
      return s.str();
    }
    std::string operator()(const std::string& s) const { return "'" + s + "'"; }
    std::string operator()(const std::vector<std::string>& l) const {
      std::string out = "[";
      for (size_t i = 0; i < l.size(); ++i) out += (i ? ", '" : "'") + l[i] + "'";
      return out + "]";
    }
  } visitor;
  return std::visit(visitor, v);
}

[[noreturn]] void fail(const Raw& r, const std::string& expected) {
  throw Error(r.where + ": key '" + r.key + "': expected " + expected + ", got " + show(r.value));
}

long long to_int(const Raw& r, long long min, long long max, const std::string& expected) {
  long long v = 0;
  if (auto* i = std::get_if<long long>(&r.value)) {
    v = *i;
  } else if (auto* s = std::get_if<std::string>(&r.value); s && r.text) {
    auto [p, ec] = std::from_chars(s->data(), s->data() + s->size(), v);
    if (ec != std::errc() || p != s->data() + s->size()) fail(r, expected);
  } else {
    fail(r, expected);
  }
  if (v < min || v > max) fail(r, expected);
  return v;
}

double to_float(const Raw& r, double min, double max, const std::string& expected) {
  double v = 0;
  if (auto* i = std::get_if<long long>(&r.value)) {
    v = static_cast<double>(*i);
  } else if (auto* d = std::get_if<double>(&r.value)) {
    v = *d;
  } else if (auto* s = std::get_if<std::string>(&r.value); s && r.text) {
    auto [p, ec] = std::from_chars(s->data(), s->data() + s->size(), v);
    if (ec != std::errc() || p != s->data() + s->size()) fail(r, expected);
  } else {
    fail(r, expected);
  }
  if (!std::isfinite(v) || v < min || v > max) fail(r, expected);
  return v;
}

bool to_bool(const Raw& r) {
  if (auto* b = std::get_if<bool>(&r.value)) return *b;
  if (auto* s = std::get_if<std::string>(&r.value); s && r.text) {
    static const std::set<std::string> yes{"true", "1", "yes", "on"}, no{"false", "0", "no", "off"};
    if (yes.count(*s)) return true;
    if (no.count(*s)) return false;
  }
  fail(r, "true or false");
}

std::string to_str(const Raw& r, const std::string& expected = "a string") {
  if (auto* s = std::get_if<std::string>(&r.value)) return *s;
  fail(r, expected);
}

std::vector<std::string> to_list(const Raw& r) {
  if (auto* l = std::get_if<std::vector<std::string>>(&r.value)) return *l;
  if (auto* s = std::get_if<std::string>(&r.value); s && r.text) {
    std::vector<std::string> out;
    std::stringstream in(*s);
    for (std::string item; std::getline(in, item, ',');) out.push_back(item);
    return out;
  }
  fail(r, "a list of strings");
}

std::string where_of(const fs::path& file, const toml::source_region& src) {
  return fmt::format("{}:{}:{}", file.filename().string(), src.begin.line, src.begin.column);
}

Raw from_toml(const std::string& key, const toml::node& node, const fs::path& file) {
  Raw r{key, std::string{}, false, where_of(file, node.source())};
  if (auto v = node.value_exact<bool>())
    r.value = *v;
  else if (auto v = node.value_exact<int64_t>())
    r.value = static_cast<long long>(*v);
  else if (auto v = node.value_exact<double>())
    r.value = *v;
  else if (auto v = node.value_exact<std::string>())
    r.value = *v;
  else if (auto* arr = node.as_array()) {
    std::vector<std::string> items;
    for (auto& item : *arr) {
      auto s = item.value_exact<std::string>();
      if (!s)
        throw Error(where_of(file, item.source()) + ": key '" + key +
                    "': expected a list of strings");
      items.push_back(*s);
    }
    r.value = items;
  } else {
    throw Error(r.where + ": key '" + key + "': unsupported value type (expected a string, " +
                "number, boolean or list of strings)");
  }
  return r;
}

}  // namespace

namespace {

std::vector<std::string> top_level_names() {
  std::vector<std::string> names;
  for (auto& k : job_keys()) names.push_back(k.key);
  return names;
}

// Applies one top-level setting to the job.
void apply(Job& job, const Raw& r, const fs::path& base) {
  const std::string& k = r.key;
  const long long big = 1 << 20;
  if (k == "scene")
    job.scene = base / to_str(r, "a path");
  else if (k == "engine")
    job.engine = to_str(r, "an engine name");
  else if (k == "output")
    job.output = base / to_str(r, "a path");
  else if (k == "width")
    job.width = int(to_int(r, 1, big, "a positive integer (pixels)"));
  else if (k == "height")
    job.height = int(to_int(r, 1, big, "a positive integer (pixels)"));
  else if (k == "frames") {
    std::string text = std::holds_alternative<long long>(r.value)
                           ? std::to_string(std::get<long long>(r.value))
                           : to_str(r, "a frame list such as \"1\", \"1-24\" or \"1,5,9-12\"");
    job.frames_from_scene = text == "scene";
    if (!job.frames_from_scene) job.frames = parse_frames(text, r.where + ": key 'frames'");
  } else if (k == "bucket") {
    std::string s = to_str(r, "tiles, samples or frames");
    if (s == "tiles")
      job.bucket = BucketKind::Tiles;
    else if (s == "samples")
      job.bucket = BucketKind::Samples;
    else if (s == "frames")
      job.bucket = BucketKind::Frames;
    else
      fail(r, "tiles, samples or frames");
  } else if (k == "bucket_size") {
    job.bucket_size = int(to_int(r, 1, big, "a positive integer (pixels, or samples)"));
  } else if (k == "spp")
    job.spp = int(to_int(r, 1, 1 << 30, "a positive number of samples"));
  else if (k == "seed")
    job.seed = std::uint64_t(to_int(r, 0, INT64_MAX, "a non-negative integer"));
  else if (k == "prefetch")
    job.prefetch = int(to_int(r, 1, 64, "an integer from 1 to 64"));
  else if (k == "threads")
    job.threads = int(to_int(r, 0, 4096, "0 (auto) or a thread count"));
  else if (k == "bit_depth") {
    job.bit_depth = int(to_int(r, 8, 16, "8 or 16"));
    if (job.bit_depth != 8 && job.bit_depth != 16) fail(r, "8 or 16");
  } else if (k == "retries")
    job.retries = int(to_int(r, 0, 100, "an integer from 0 to 100"));
  else if (k == "bucket_timeout")
    job.bucket_timeout = to_float(r, 0, 1e7, "seconds (0: no limit)");
  else if (k == "engine_memory_limit") {
    const char* expected =
        "a size in bytes with an optional K, M or G suffix (512M, 2G; 0: no limit)";
    std::optional<std::uint64_t> bytes;
    if (auto* i = std::get_if<long long>(&r.value); i && *i >= 0)
      bytes = std::uint64_t(*i);
    else if (auto* s = std::get_if<std::string>(&r.value))
      bytes = parse_byte_size(*s);
    if (!bytes) fail(r, expected);
    job.engine_memory_limit = *bytes;
  } else if (k == "trust_scene")
    job.trust_scene = to_bool(r);
  else if (k == "rank_timeout")
    job.rank_timeout = to_float(r, 3, 1e7, "seconds (at least 3) without a word from a rank");
  else if (k == "max_rank_failures")
    job.max_rank_failures = int(to_int(r, 1, 1000000, "a count of 1 or more"));
  else if (k == "journal")
    job.journal = to_bool(r);
  else if (k == "resume")
    job.resume = to_bool(r);
  else if (k == "fresh")
    job.fresh = to_bool(r);
  else if (k == "stage") {
    const auto* s = std::get_if<std::string>(&r.value);
    job.stage = s && *s == "auto" ? StageMode::Auto
                : to_bool(r)      ? StageMode::Always
                                  : StageMode::Never;
  } else if (k == "emulate_speeds") {
    job.emulate_speeds.clear();
    for (const std::string& item : to_list(r)) {
      char* end = nullptr;
      const double v = std::strtod(item.c_str(), &end);
      if (item.empty() || *end || !(v > 0) || v > 1e6)
        fail(r, "a list of positive relative speeds, one per worker rank (e.g. 1,0.5,0.25)");
      job.emulate_speeds.push_back(v);
    }
  } else if (k == "emulate_factor")
    job.emulate_factor =
        to_float(r, 1, 1e6, "a factor F of 1 or more (seconds of wait per CPU second)");
  else if (k == "schedule") {
    if (!parse_policy(to_str(r), job.schedule)) fail(r, "sequential, cost, split or duplicate");
  } else if (k == "costs_from")
    job.costs_from = base / to_str(r, "a path to a report");
  else if (k == "report")
    job.report = to_bool(r);
  else if (k == "serve") {
    const std::string text = std::holds_alternative<long long>(r.value)
                                 ? std::to_string(std::get<long long>(r.value))
                                 : to_str(r, "[ADDR:]PORT, e.g. 8080 or 0.0.0.0:8080");
    std::tie(job.serve_host, job.serve_port) = parse_serve_address(text, r.where + ": key 'serve'");
  } else
    throw Error(r.where + ": unknown key '" + k + "'" + suggestion(k, top_level_names()));
}

OptionValue convert_option(const OptionSpec& spec, const Raw& r) {
  using T = OptionSpec::Type;
  switch (spec.type) {
    case T::Bool:
      return to_bool(r);
    case T::Int: {
      std::ostringstream e;
      e << "an integer from " << (long long)spec.min << " to " << (long long)spec.max;
      return to_int(r, (long long)std::max(spec.min, -9e18), (long long)std::min(spec.max, 9e18),
                    e.str());
    }
    case T::Float: {
      std::ostringstream e;
      e << "a number from " << spec.min << " to " << spec.max;
      return to_float(r, spec.min, spec.max, e.str());
    }
    case T::String: {
      std::string s = to_str(r);
      if (!spec.choices.empty() &&
          std::find(spec.choices.begin(), spec.choices.end(), s) == spec.choices.end()) {
        std::string c;
        for (auto& x : spec.choices) c += (c.empty() ? "" : ", ") + x;
        fail(r, "one of " + c);
      }
      return s;
    }
    case T::StringList:
      return to_list(r);
    case T::FloatOrOff: {
      if (auto* s = std::get_if<std::string>(&r.value); s && *s == "off") return std::string("off");
      std::ostringstream e;
      e << "\"off\" or a number from " << spec.min << " to " << spec.max;
      return to_float(r, spec.min, spec.max, e.str());
    }
  }
  fail(r, "a value");
}

bool is_engine(const std::string& name) {
  auto& n = engine_names();
  return std::find(n.begin(), n.end(), name) != n.end();
}

std::string engine_list() {
  std::string s;
  for (auto& n : engine_names()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace

const std::vector<KeyDoc>& job_keys() {
  static const std::vector<KeyDoc> keys{
      {"scene", "PATH", "scene file (.pov); in a job file, relative to the job file", ""},
      {"engine", "NAME", "builtin, povray or blender", "from the scene's extension"},
      {"output", "PATH", "image to write (.png, .tif, .exr); '#' runs become the frame number",
       "<scene name>.png"},
      {"width", "PX", "image width in pixels", "320; a .blend's own (resolution x percentage)"},
      {"height", "PX", "image height in pixels", "240; a .blend's own"},
      {"frames", "LIST", "frames to render: 1, 1-24, 1,5,9-12, or scene (the scene's own range)",
       "1; a .blend's current frame"},
      {"bucket", "KIND", "how a frame is cut: tiles, samples (sample ranges), frames", "tiles"},
      {"bucket_size", "N",
       "tile edge in pixels (tiles, frames x tiles), or samples per bucket (samples)",
       "32 for tiles (povray: about 3 tiles per worker, blender: 6), whole frame for frames, spp/8 "
       "for samples"},
      {"spp", "N", "samples per pixel", "16; a .blend's cycles.samples"},
      {"seed", "N", "random seed; the image is a function of it", "0"},
      {"prefetch", "K", "buckets a worker holds, so it never waits for a round trip",
       "2, or the engine's"},
      {"threads", "N", "render threads per rank (0: the host's cores shared among its ranks)", "0"},
      {"bit_depth", "8|16", "bits per channel for PNG and TIFF output",
       "8; 16 for a .blend whose output is 16-bit"},
      {"retries", "N", "times a failed bucket is tried again (on another rank if there is one)",
       "2"},
      {"bucket_timeout", "SECONDS", "kill an engine that takes longer on one bucket (0: no limit)",
       "0"},
      {"engine_memory_limit", "BYTES",
       "memory each POV-Ray or Blender process may hold resident, or the built-in engine's "
       "scene may take (512M, 2G); over it the bucket fails and is retried (0: no limit)",
       "0"},
      {"trust_scene", "BOOL", "let the scene run scripts stored in it (Blender); off: never",
       "false"},
      {"rank_timeout", "SECONDS",
       "a rank not heard from for this long (no result, no heartbeat) is lost; its buckets go "
       "to the others",
       "60"},
      {"max_rank_failures", "N",
       "a rank whose engine failed this many buckets gets no more (blocklisted)", "3"},
      {"journal", "BOOL",
       "keep every finished bucket in <output>.journal until the frame is written (--resume)",
       "true"},
      {"resume", "BOOL", "render only the buckets the journal does not hold", "false"},
      {"emulate_speeds", "LIST",
       "benchmarking aid: one relative speed per worker rank; a bucket takes F x its CPU cost / "
       "speed (F fits the ranks' demand to the cores)",
       ""},
      {"emulate_factor", "F",
       "benchmarking aid: the factor F of emulate_speeds, refused when the ranks' demand "
       "(sum of speeds / F) exceeds the cores",
       "sum of speeds / cores, at least 1"},
      {"schedule", "POLICY",
       "bucket order and tail: sequential (partition order), cost (most expensive first), split "
       "(cost, and the last buckets cut in parts), duplicate (cost, and a straggler's bucket "
       "rendered again by an idle rank; the first result wins); the pixels are the same",
       "cost"},
      {"costs_from", "PATH",
       "a report of an earlier run whose per-pixel costs predict the buckets' (cost, split, "
       "duplicate); later frames also learn from the frame before",
       "this job's report from its last run, if any"},
      {"fresh", "BOOL", "discard a journal left by an earlier run of the job", "false"},
      {"stage", "auto|BOOL",
       "send the scene and the files it reads to hosts without them (no shared file system); "
       "auto: where a rank cannot read the scene",
       "auto"},
      {"report", "BOOL", "write <output>.report.json, .report.html, .complexity.png and .nodes.png",
       "true"},
      {"serve", "[ADDR:]PORT",
       "serve a read-only page of the render while it runs, at http://ADDR:PORT/ (/status: "
       "JSON); port 0 takes any free one",
       "off; ADDR 127.0.0.1"},
  };
  return keys;
}

std::string to_string(BucketKind kind) {
  switch (kind) {
    case BucketKind::Tiles:
      return "tiles";
    case BucketKind::Samples:
      return "samples";
    case BucketKind::Frames:
      return "frames";
  }
  return "?";
}

std::vector<int> parse_frames(const std::string& text, const std::string& where) {
  auto bad = [&](const std::string& why) -> Error {
    return Error(where + ": " + why + " in frame list '" + text +
                 "' (expected e.g. \"1\", \"1-24\" or \"1,5,9-12\")");
  };
  auto number = [&](const std::string& s) {
    int v = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || p != s.data() + s.size() || v < 0)
      throw bad("'" + s + "' is not a frame number");
    return v;
  };
  std::set<int> frames;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ',');) {
    part.erase(std::remove(part.begin(), part.end(), ' '), part.end());
    auto dash = part.find('-');
    int first = number(dash == std::string::npos ? part : part.substr(0, dash));
    int last = dash == std::string::npos ? first : number(part.substr(dash + 1));
    if (last < first) throw bad("range " + part + " runs backwards");
    if (last - first > 1000000) throw bad("range " + part + " is too long");
    for (int f = first; f <= last; ++f)
      if (!frames.insert(f).second) throw bad(fmt::format("frame {} is listed twice", f));
  }
  if (frames.empty()) throw bad("no frames");
  return {frames.begin(), frames.end()};
}

std::pair<std::string, int> parse_serve_address(const std::string& text, const std::string& where) {
  auto bad = [&](const std::string& why) {
    return Error(where + ": '" + text + "': " + why +
                 " (expected [ADDR:]PORT, e.g. 8080, 0.0.0.0:8080 or [::1]:8080)");
  };
  std::string host = "127.0.0.1", port = text;
  if (const auto colon = text.rfind(':'); colon != std::string::npos) {
    host = text.substr(0, colon), port = text.substr(colon + 1);
    if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
      host = host.substr(1, host.size() - 2);
    if (host.empty()) throw bad("no address before the ':'");
    if (host.find_first_of(" /[]") != std::string::npos)
      throw bad("'" + host + "' is not an address");
  }
  int n = -1;
  auto [p, ec] = std::from_chars(port.data(), port.data() + port.size(), n);
  if (port.empty() || ec != std::errc() || p != port.data() + port.size() || n < 0 || n > 65535)
    throw bad("'" + port + "' is not a port (0 to 65535)");
  return {host, n};
}

std::string Job::origin_of(const std::string& key) const {
  if (auto it = set_at.find(key); it != set_at.end()) return it->second;
  if (auto it = from_scene.find(key); it != from_scene.end())
    return scene.filename().string() + " (" + it->second + ")";
  if (auto it = from_engine.find(key); it != from_engine.end())
    return "engine " + engine + " (" + it->second + ")";
  return "default";
}

int Job::effective_bucket_size() const {
  if (bucket_size > 0) return bucket_size;
  switch (bucket) {
    case BucketKind::Tiles:
      return 32;
    case BucketKind::Frames:
      return std::max(width, height);
    case BucketKind::Samples:
      return std::max(1, spp / 8);
  }
  return 32;
}

void Job::name_frames() {
  if (frames.size() > 1 && output.filename().string().find('#') == std::string::npos)
    output =
        output.parent_path() / (output.stem().string() + "_####" + output.extension().string());
}

// The output's file name with its first run of '#' replaced by `first` (or "first-last"),
// each number zero-padded to the run's length.
static fs::path name_with_frames(const fs::path& output, int first, int last) {
  std::string s = output.filename().string();
  auto at = s.find('#');
  if (at == std::string::npos) return output;
  auto end = s.find_first_not_of('#', at);
  size_t n = (end == std::string::npos ? s.size() : end) - at;
  auto pad = [n](int f) {
    std::string d = std::to_string(f);
    return d.size() < n ? std::string(n - d.size(), '0') + d : d;
  };
  std::string frames = first == last ? pad(first) : pad(first) + "-" + pad(last);
  return output.parent_path() / (s.substr(0, at) + frames + s.substr(at + n));
}

fs::path Job::output_for_frame(int frame) const { return name_with_frames(output, frame, frame); }

fs::path Job::report_base() const {
  return name_with_frames(output, frames.front(), frames.back());
}

fs::path Job::journal_path() const {
  fs::path p = report_base();
  p += ".journal";
  return p;
}

Job load_job(const fs::path& input, const std::vector<Setting>& command_line) {
  if (!fs::exists(input)) throw Error(input.string() + ": no such file");
  if (lower_extension(input) != ".toml") return load_job_text(input, nullptr, command_line);
  std::ifstream in(input, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in) throw Error(input.string() + ": cannot read the job file");
  const std::string toml = text.str();
  return load_job_text(input, &toml, command_line);
}

Job load_job_text(const fs::path& input, const std::string* toml_text,
                  const std::vector<Setting>& command_line) {
  Job job;
  std::map<std::string, std::string> where;  // key -> where it was last set
  std::vector<Raw> engine_raws;              // "engine.key" settings, applied once engine known

  if (toml_text) {
    job.job_file = input;
    toml::table table;
    try {
      table = toml::parse(*toml_text, input.string());
    } catch (const toml::parse_error& e) {
      throw Error(where_of(input, e.source()) + ": " + std::string(e.description()));
    }
    fs::path base = input.parent_path();
    for (auto& [key_view, node] : table) {
      std::string key(key_view.str());
      if (auto* sub = node.as_table()) {
        for (auto& [k, n] : *sub) {
          if (n.is_table())
            throw Error(where_of(input, n.source()) + ": key '" + key + "." + std::string(k.str()) +
                        "': nested tables are not job keys");
          engine_raws.push_back(from_toml(key + "." + std::string(k.str()), n, input));
        }
        if (!is_engine(key))
          throw Error(where_of(input, node.source()) + ": table [" + key +
                      "] is not an engine of this build (engines: " + engine_list() + ")" +
                      suggestion(key, engine_names()));
        continue;
      }
      Raw r = from_toml(key, node, input);
      apply(job, r, base);
      where[key] = r.where;
    }
    if (job.scene.empty())
      throw Error(input.string() + ": key 'scene' is missing (the scene file to render)");
  } else {
    job.scene = input;
  }

  for (auto& s : command_line) {
    Raw r{s.key, s.value, true, s.where};
    if (s.key.find('.') != std::string::npos) {
      engine_raws.push_back(r);
      continue;
    }
    apply(job, r, fs::current_path());
    where[s.key] = s.where;
  }

  // The engine: named, or from the scene's extension.
  auto scene_ext = job.scene.extension().string();
  if (job.engine.empty()) {
    if (scene_ext == ".pov")
      job.engine = "builtin";
    else if (scene_ext == ".blend")
      job.engine = "blender";
    else
      throw Error(job.scene.string() + ": cannot tell the engine from the extension '" + scene_ext +
                  "' (give --engine " + engine_list() + ")");
  }
  if (!is_engine(job.engine))
    throw Error((where.count("engine") ? where["engine"] : "command line") + ": key 'engine': '" +
                job.engine + "' is not an engine of this build (expected one of: " + engine_list() +
                ")" + suggestion(job.engine, engine_names()));
  if (!fs::is_regular_file(job.scene))
    throw Error((where.count("scene") ? where["scene"] + ": key 'scene': " : "") +
                job.scene.string() + ": no such scene file");

  // Engine table: defaults, then the job file's table, then --set engine.key=value.
  const auto& specs = engine_options(job.engine);
  for (auto& spec : specs) job.engine_options.values[spec.key] = spec.default_value;
  for (auto& r : engine_raws) {
    auto dot = r.key.find('.');
    std::string table = r.key.substr(0, dot), key = r.key.substr(dot + 1);
    if (!is_engine(table))
      throw Error(r.where + ": key '" + r.key + "': '" + table +
                  "' is not an engine of this build (engines: " + engine_list() + ")");
    const auto& table_specs = engine_options(table);
    auto it =
        std::find_if(table_specs.begin(), table_specs.end(), [&](auto& s) { return s.key == key; });
    if (it == table_specs.end()) {
      std::vector<std::string> known;
      for (auto& s : table_specs) known.push_back(s.key);
      throw Error(r.where + ": unknown key '" + key + "' in [" + table + "]" +
                  suggestion(key, known));
    }
    OptionValue v = convert_option(*it, r);
    if (table == job.engine) job.engine_options.values[key] = v;
  }

  job.set_at = where;
  if (job.output.empty()) job.output = fs::current_path() / (job.scene.stem().string() + ".png");
  job.name_frames();
  if (job.output.parent_path().string().find('#') != std::string::npos)
    throw Error(where["output"] + ": key 'output': '#' frame placeholders belong in the file name");
  return job;
}

void check_output(const fs::path& path, const std::string& where) {
  std::string ext = lower_extension(path);
  static const std::vector<std::string> known{".png", ".exr", ".tif", ".tiff"};
  if (std::find(known.begin(), known.end(), ext) == known.end())
    throw Error(where + ": key 'output': '" + path.string() +
                "' has no image extension this tool writes (expected .png, .tif or .exr)");
  // Missing directories are made when the image is written; the nearest existing one must
  // be a writable directory.
  fs::path dir = fs::absolute(path).parent_path();
  while (!fs::exists(dir) && dir.has_parent_path() && dir != dir.parent_path())
    dir = dir.parent_path();
  if (!fs::is_directory(dir))
    throw Error(where + ": key 'output': '" + dir.string() + "' is not a directory");
  if (access(dir.c_str(), W_OK) != 0)
    throw Error(where + ": key 'output': directory '" + dir.string() + "' is not writable");
  if (fs::is_directory(path))
    throw Error(where + ": key 'output': '" + path.string() + "' is a directory");
}

}  // namespace dispatcher
