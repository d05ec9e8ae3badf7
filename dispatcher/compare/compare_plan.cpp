#include "dispatcher/compare/compare_plan.h"

#include "dispatcher/run/render_run.h"

#include <algorithm>
#include <charconv>
#include <set>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

// Job keys that name what is compared, not how it is rendered.
const std::set<std::string> kNotSweepable{"scene",  "engine",      "output", "report",
                                          "frames", "trust_scene", "bucket"};

std::string normal_key(std::string key) {
  std::replace(key.begin(), key.end(), '-', '_');
  return key;
}

bool is_job_key(const std::string& key) {
  for (auto& k : job_keys())
    if (k.key == key) return true;
  return false;
}

bool is_engine_key(const std::string& engine, const std::string& key) {
  for (auto& s : engine_options(engine))
    if (s.key == key) return true;
  return false;
}

int positive_int(const std::string& text, const std::string& where, const std::string& key) {
  int v = 0;
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || p != text.data() + text.size() || v < 1)
    throw Error(where + ": key '" + key + "': expected a positive number of samples, got '" + text +
                "'");
  return v;
}

std::string samples_list(const std::vector<int>& counts) {
  std::string s;
  for (int k : counts) s += (s.empty() ? "" : ",") + std::to_string(k);
  return s;
}

}  // namespace

std::string shown_settings(const std::vector<std::pair<std::string, std::string>>& shown) {
  std::string s;
  for (auto& [k, v] : shown) s += (s.empty() ? "" : " ") + k + "=" + v;
  return s.empty() ? "defaults" : s;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= text.size()) {
    size_t comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    std::string item = text.substr(start, comma - start);
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    if (!item.empty()) out.push_back(item);
    start = comma + 1;
  }
  return out;
}

SweepAxis parse_sweep(const std::string& text, const std::vector<std::string>& engines) {
  SweepAxis axis;
  axis.where = "command line (--sweep " + text + ")";
  auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw Error(axis.where + ": expected ENGINE.KEY=V1,V2,... (e.g. builtin.spp=1,4,16)");
  std::string lhs = text.substr(0, eq);
  auto dot = lhs.find('.');
  if (dot == std::string::npos)
    throw Error(axis.where + ": key '" + lhs + "': name the engine, e.g. builtin." + lhs +
                " (sweeps are per engine)");
  axis.engine = lhs.substr(0, dot);
  axis.shown_key = normal_key(lhs.substr(dot + 1));
  const std::string& key = axis.shown_key;
  if (std::find(engine_names().begin(), engine_names().end(), axis.engine) == engine_names().end())
    throw Error(axis.where + ": '" + axis.engine + "' is not an engine of this build" +
                suggestion(axis.engine, engine_names()));
  if (std::find(engines.begin(), engines.end(), axis.engine) == engines.end())
    throw Error(axis.where + ": engine '" + axis.engine +
                "' is swept but not compared (add it to --engines)");
  axis.values = split_list(text.substr(eq + 1));
  if (axis.values.empty()) throw Error(axis.where + ": key '" + key + "': no values");

  // Samples per pixel: the job's spp, spelled spp or (Blender's word) samples.
  if (key == "spp" ||
      (key == "samples" && (axis.engine == "blender" || axis.engine == "builtin"))) {
    axis.setting_key = "spp";
    axis.samples = true;
    return axis;
  }
  if (is_job_key(key)) {
    if (kNotSweepable.count(key))
      throw Error(axis.where + ": key '" + key + "' cannot be swept (it names what is compared)");
    axis.setting_key = key;
    return axis;
  }
  if (is_engine_key(axis.engine, key)) {
    axis.setting_key = axis.engine + "." + key;
    return axis;
  }
  std::vector<std::string> known;
  for (auto& k : job_keys())
    if (!kNotSweepable.count(k.key)) known.push_back(k.key);
  for (auto& s : engine_options(axis.engine)) known.push_back(s.key);
  throw Error(axis.where + ": unknown key '" + key + "' for engine '" + axis.engine + "'" +
              suggestion(key, known));
}

std::vector<PlannedRender> make_plan(const CompareOptions& options,
                                     const std::map<std::string, std::string>& refusals,
                                     const std::map<std::string, fs::path>& inputs) {
  std::map<std::string, std::vector<SweepAxis>> axes;
  for (auto& s : options.sweeps) {
    SweepAxis a = parse_sweep(s, options.engines);
    for (auto& other : axes[a.engine])
      if (other.setting_key == a.setting_key)
        throw Error(a.where + ": key '" + a.shown_key + "' is swept twice for " + a.engine);
    axes[a.engine].push_back(a);
  }

  // A job as `render` would load it: checks every value, and gives the spp.
  auto load = [&](const PlannedRender& p) {
    std::vector<Setting> all = options.settings;
    all.push_back({"engine", p.engine, "command line (--engines)"});
    all.insert(all.end(), p.settings.begin(), p.settings.end());
    return load_job(p.input, all);
  };

  std::vector<PlannedRender> plan;
  for (auto& engine : options.engines) {
    if (refusals.count(engine)) {
      PlannedRender p;
      p.engine = engine;
      p.refusal = refusals.at(engine);
      plan.push_back(p);
      continue;
    }
    const auto& engine_axes = axes[engine];
    const SweepAxis* samples = nullptr;
    std::vector<const SweepAxis*> others;
    for (auto& a : engine_axes) {
      if (a.samples)
        samples = &a;
      else
        others.push_back(&a);
    }

    // Every combination of the other keys' values; samples as a prefix sweep where it can.
    std::vector<size_t> at(others.size(), 0);
    for (bool more = true; more;) {
      PlannedRender base;
      base.engine = engine;
      base.input = options.input;
      base.settings.push_back({"scene", fs::absolute(inputs.at(engine)).string(), "compare"});
      for (size_t i = 0; i < others.size(); ++i) {
        base.shown.push_back({others[i]->shown_key, others[i]->values[at[i]]});
        base.settings.push_back(
            {others[i]->setting_key, others[i]->values[at[i]], others[i]->where});
      }
      if (samples) {
        std::vector<int> counts;
        for (auto& v : samples->values)
          counts.push_back(positive_int(v, samples->where, samples->shown_key));
        std::sort(counts.begin(), counts.end());
        counts.erase(std::unique(counts.begin(), counts.end()), counts.end());
        PlannedRender whole = base;
        whole.settings.push_back({"spp", std::to_string(counts.back()), samples->where});
        Job job = load(whole);
        EngineJob ej = engine_job(job, 1);
        if (make_engine(engine)->capabilities(ej).sample_ranges) {
          whole.spp = job.spp;
          whole.prefix_samples = counts;
          whole.shown.insert(whole.shown.begin(), {samples->shown_key, samples_list(counts)});
          plan.push_back(whole);
        } else {
          for (int n : counts) {
            PlannedRender one = base;
            one.shown.insert(one.shown.begin(), {samples->shown_key, std::to_string(n)});
            one.settings.push_back({"spp", std::to_string(n), samples->where});
            one.spp = load(one).spp;
            plan.push_back(one);
          }
        }
      } else {
        base.spp = load(base).spp;
        plan.push_back(base);
      }
      more = false;
      for (size_t i = 0; i < at.size() && !more; ++i) {
        if (++at[i] < others[i]->values.size())
          more = true;
        else
          at[i] = 0;
      }
    }
  }

  if (!options.reference.empty()) {
    const std::string where = "command line (--reference " + options.reference + ")";
    auto colon = options.reference.find(':');
    PlannedRender ref;
    ref.engine = options.reference.substr(0, colon);
    ref.common_reference = true;
    if (std::find(engine_names().begin(), engine_names().end(), ref.engine) == engine_names().end())
      throw Error(where + ": '" + ref.engine + "' is not an engine of this build" +
                  suggestion(ref.engine, engine_names()));
    if (!inputs.count(ref.engine) && !refusals.count(ref.engine))
      throw Error(where + ": engine '" + ref.engine + "' is not compared (add it to --engines)");
    if (refusals.count(ref.engine)) {
      ref.refusal = refusals.at(ref.engine);
    } else {
      ref.input = options.input;
      ref.settings.push_back({"scene", fs::absolute(inputs.at(ref.engine)).string(), "compare"});
      if (colon != std::string::npos)
        for (auto& kv : split_list(options.reference.substr(colon + 1))) {
          SweepAxis a = parse_sweep(ref.engine + "." + kv, options.engines);
          if (a.values.size() != 1)
            throw Error(where + ": key '" + a.shown_key + "': one value, not a list");
          ref.shown.push_back({a.shown_key, a.values[0]});
          ref.settings.push_back({a.setting_key, a.values[0], where});
        }
      ref.spp = load(ref).spp;
    }
    plan.push_back(ref);
  }
  return plan;
}

}  // namespace dispatcher
