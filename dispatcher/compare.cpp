#include "dispatcher/compare.h"

#include "dispatcher/blend_export.h"
#include "dispatcher/film.h"
#include "dispatcher/render_run.h"
#include "dispatcher/report.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <cstdlib>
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

// The message of rank 0 on every rank; throws it when it is not empty.
void throw_if_rank0_failed(std::string error, MPI_Comm comm) {
  int n = int(error.size());
  MPI_Bcast(&n, 1, MPI_INT, 0, comm);
  error.resize(size_t(n));
  MPI_Bcast(error.data(), n, MPI_CHAR, 0, comm);
  if (!error.empty()) throw Error(error);
}

std::string file_safe(const std::string& s) {
  std::string out;
  for (char c : s)
    out += std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' ? c : '-';
  return out;
}

std::string samples_list(const std::vector<int>& counts) {
  std::string s;
  for (int k : counts) s += (s.empty() ? "" : ",") + std::to_string(k);
  return s;
}

std::string shown_settings(const std::vector<std::pair<std::string, std::string>>& shown) {
  std::string s;
  for (auto& [k, v] : shown) s += (s.empty() ? "" : " ") + k + "=" + v;
  return s.empty() ? "defaults" : s;
}

// Each engine's own reference: the most samples, then the lowest POV-Ray anti-aliasing
// threshold (off is the least work), then the longest time.
bool less_expensive(const CompareRow& a, const CompareRow& b) {
  auto aa = [](const CompareRow& r) {
    auto at = r.settings.find("antialias=");
    if (at == std::string::npos) return 0.0;
    std::string v = r.settings.substr(at + 10, r.settings.find(' ', at) - at - 10);
    if (v == "off") return 0.0;
    double t = std::atof(v.c_str());
    return t > 0 ? 1.0 / t : 0.0;
  };
  return std::make_tuple(a.samples, aa(a), a.wall_seconds) <
         std::make_tuple(b.samples, aa(b), b.wall_seconds);
}

void compute_metrics(CompareResult& result, const fs::path& dir) {
  std::map<std::string, DisplayImage> images;
  for (auto& r : result.rows)
    if (r.ok) images[r.id] = read_display_image(dir / r.image);
  // Own references.
  std::map<std::string, const CompareRow*> own;
  for (auto& r : result.rows)
    if (r.ok && !r.common_reference) {
      auto& best = own[r.engine];
      if (!best || less_expensive(*best, r)) best = &r;
    }
  // The common reference: the --reference run, or the first engine's own reference.
  const CompareRow* common = nullptr;
  for (auto& r : result.rows)
    if (r.ok && r.common_reference) common = &r;
  bool asked_for = std::any_of(result.rows.begin(), result.rows.end(),
                               [](auto& r) { return r.common_reference; });
  if (!common && !asked_for)
    for (auto& e : result.engines)
      if (own.count(e)) {
        common = own[e];
        break;
      }
  if (!common) result.notes.push_back("no common reference rendered: no cross-engine error");
  std::string common_id = common ? common->id : "";
  std::map<std::string, std::string> own_id;
  for (auto& [e, r] : own) own_id[e] = r->id;

  fs::create_directories(dir / "heat");
  for (auto& r : result.rows) {
    if (!r.ok) continue;
    const DisplayImage& img = images[r.id];
    const bool asked_reference = r.common_reference;  // the --reference render, no sweep's
    r.common_reference = r.id == common_id;
    if (own_id.count(r.engine) && !asked_reference) {
      const DisplayImage& ref = images[own_id[r.engine]];
      r.own_reference = r.id == own_id[r.engine];
      if (ref.width == img.width && ref.height == img.height) {
        r.own = compare_images(img, ref);
        r.heat_map = "heat/" + r.id + ".png";
        write_image(dir / r.heat_map, img.width, img.height, 3,
                    heat_map(img, ref, result.heat_full_scale), 8, Encoding::Display);
      } else {
        result.notes.push_back(r.id + ": not the size of its reference, so no error");
      }
    }
    if (common) {
      const DisplayImage& ref = images[common_id];
      if (ref.width == img.width && ref.height == img.height) r.common = compare_images(img, ref);
    }
  }
  if (common)
    result.notes.push_back("common reference: " + common->engine + " " + common->settings);
}

// The rows of one finished render: one, or one per prefix with its image taken from the film
// and its time the share of the render's bucket seconds spent on the prefix's buckets.
std::vector<CompareRow> rows_of_run(const PlannedRender& p, const CompareRow& row,
                                    const RenderOutcome& out, const fs::path& dir) {
  const RunReport& report = *out.report;
  if (p.prefix_samples.empty()) {
    CompareRow one = row;
    one.ok = true;
    one.wall_seconds = report.wall_seconds;
    one.cpu_seconds = out.cpu_seconds;
    one.image = "images/" + row.id + ".png";
    return {one};
  }
  std::vector<CompareRow> rows;
  const std::string base = fs::path(report.job.output).stem().string();
  double all_seconds = 0;
  for (auto& b : report.buckets) all_seconds += b.seconds;
  for (int k : p.prefix_samples) {
    CompareRow pr = row;
    pr.ok = true;
    pr.prefix = true;
    pr.derived_time = k != p.prefix_samples.back();
    pr.samples = k;
    const std::string& key = p.shown.front().first;
    pr.settings = key + "=" + std::to_string(k);
    for (size_t j = 1; j < p.shown.size(); ++j)
      pr.settings += " " + p.shown[j].first + "=" + p.shown[j].second;
    pr.id = base + "_" + key + "-" + std::to_string(k);
    double mine = 0;
    for (auto& b : report.buckets)
      if (b.bucket.sample_end <= k) mine += b.seconds;
    const double share = all_seconds > 0 ? mine / all_seconds : 1.0;
    pr.wall_seconds = report.wall_seconds * share;
    pr.cpu_seconds = out.cpu_seconds * share;
    pr.image = "images/" + pr.id + ".png";
    const auto& pixels = out.prefixes.at(k);
    const int w = report.job.width, h = report.job.height;
    write_image(dir / pr.image, w, h, out.channels, pixels, 8, out.encoding);
    if (out.encoding == Encoding::Linear)  // for exact checks against separate renders
      write_image(dir / "images" / (pr.id + ".exr"), w, h, out.channels, pixels, 32);
    rows.push_back(pr);
  }
  std::error_code ec;
  fs::remove(report.job.output, ec);  // the whole render is the last prefix's image
  return rows;
}

}  // namespace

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

int run_compare(const CompareOptions& options, MPI_Comm comm) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (options.engines.empty()) throw Error("command line (--engines): no engines given");
  for (auto& e : options.engines) {
    if (std::find(engine_names().begin(), engine_names().end(), e) == engine_names().end())
      throw Error("command line (--engines): '" + e + "' is not an engine of this build" +
                  suggestion(e, engine_names()));
    if (std::count(options.engines.begin(), options.engines.end(), e) > 1)
      throw Error("command line (--engines): '" + e + "' is listed twice");
  }

  // What scene is it? A job file names one; its other keys apply to every run.
  Job probe = load_job(options.input, options.settings);
  if (probe.frames.size() != 1 || probe.frames_from_scene)
    throw Error("key 'frames': compare renders one frame (give a single frame number)");
  std::string ext = probe.scene.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  const fs::path dir = fs::absolute(options.dir);
  {
    std::string error;
    if (rank == 0) {
      std::error_code ec;
      fs::create_directories(dir / "images", ec);
      if (ec)
        error =
            "command line (-o): cannot make the directory " + dir.string() + ": " + ec.message();
    }
    throw_if_rank0_failed(error, comm);
  }

  std::map<std::string, std::string> refusals;
  std::map<std::string, fs::path> inputs;
  CompareResult result;
  result.scene = probe.scene.string();
  result.width = probe.width, result.height = probe.height;
  result.target_rmse = options.target_rmse;
  result.engines = options.engines;
  auto wants = [&](const std::string& e) {
    return std::find(options.engines.begin(), options.engines.end(), e) != options.engines.end();
  };
  if (ext == ".blend") {
    if (wants("blender")) inputs["blender"] = probe.scene;
    if (wants("povray") || wants("builtin")) {
      // Rank 0 exports; every rank reads the file from DIR (a shared file system on a cluster).
      BlendExport request{probe.scene,      dir,          probe.scene.stem().string(),
                          probe.width,      probe.height, !options.no_radiosity,
                          probe.trust_scene};
      std::string error;
      if (rank == 0) try {
          std::fprintf(stderr, "compare: exporting %s to POV-Ray with Blender's render_povray\n",
                       probe.scene.c_str());
          export_blend_to_pov(request);
        } catch (const Error& e) {
          error = e.what();
        }
      try {
        throw_if_rank0_failed(error, comm);
        fs::path pov = dir / (request.name + ".pov");
        result.exported_pov = pov.filename().string();
        for (auto e : {"povray", "builtin"})
          if (wants(e)) inputs[e] = pov;
      } catch (const Error& e) {
        for (auto e2 : {"povray", "builtin"})
          if (wants(e2)) refusals[e2] = e.what();
      }
    }
  } else if (ext == ".pov") {
    for (auto e : {"povray", "builtin"})
      if (wants(e)) inputs[e] = probe.scene;
    if (wants("blender"))
      refusals["blender"] = "Blender renders .blend scenes; there is no Blender form of a .pov";
  } else {
    throw Error(probe.scene.string() + ": compare takes .pov and .blend scenes");
  }

  std::vector<PlannedRender> plan = make_plan(options, refusals, inputs);

  bool any_prefix = false;
  for (size_t i = 0; i < plan.size(); ++i) {
    const PlannedRender& p = plan[i];
    // The file-safe name: engine and swept values (a prefix sweep's rows add their count).
    std::string id = (p.common_reference ? "reference_" : "") + p.engine;
    for (size_t j = p.prefix_samples.empty() ? 0 : 1; j < p.shown.size(); ++j)
      id += "_" + file_safe(p.shown[j].first + "-" + p.shown[j].second);
    if (p.shown.empty()) id += "_defaults";
    if (rank == 0)
      std::fprintf(stderr, "compare: run %zu of %zu: %s %s%s\n", i + 1, plan.size(),
                   p.engine.c_str(), shown_settings(p.shown).c_str(),
                   p.prefix_samples.empty() ? "" : " (one render, every prefix kept)");
    CompareRow row;
    row.engine = p.engine;
    row.common_reference = p.common_reference;
    row.samples = p.spp;
    row.id = id;
    if (!p.prefix_samples.empty())
      row.id += "_" + file_safe(p.shown[0].first + "-" + p.shown[0].second);
    row.settings = shown_settings(p.shown);
    if (!p.refusal.empty()) {
      row.error = p.refusal;
      if (rank == 0) std::fprintf(stderr, "compare: %s: %s\n", p.engine.c_str(), row.error.c_str());
      result.rows.push_back(row);
      continue;
    }
    RenderRequest request;
    request.input = p.input;
    request.settings = options.settings;
    request.settings.push_back({"engine", p.engine, "command line (--engines)"});
    request.settings.insert(request.settings.end(), p.settings.begin(), p.settings.end());
    request.settings.push_back({"output", (dir / "images" / (id + ".png")).string(), "compare"});
    request.settings.push_back({"report", "false", "compare"});
    request.prefix_samples = p.prefix_samples;
    request.verbose = false;
    MPI_Comm run_comm;  // a communicator of its own: nothing of one run reaches the next
    MPI_Comm_dup(comm, &run_comm);
    RenderOutcome out = render_job(request, run_comm);
    MPI_Comm_free(&run_comm);
    if (rank != 0) continue;

    if (out.code != 0) {
      row.error = out.error;
      std::fprintf(stderr, "compare: %s %s: %s\n", p.engine.c_str(), row.settings.c_str(),
                   row.error.c_str());
      result.rows.push_back(row);
      continue;
    }
    try {  // rank 0 alone from here: an error must not leave the others in the next run
      auto rows = rows_of_run(p, row, out, dir);
      result.rows.insert(result.rows.end(), rows.begin(), rows.end());
      any_prefix |= !p.prefix_samples.empty();
    } catch (const Error& e) {
      row.error = e.what();
      result.rows.push_back(row);
    }
  }
  if (rank != 0) return 0;

  result.notes.push_back(
      "error on display-referred values: RGB in [0, 1] as written to 8-bit PNG (sRGB), so "
      "1/255 is one 8-bit step; relative MSE is the mean of (x - r)^2 / (r^2 + 0.01)");
  result.notes.push_back(
      "own reference: each engine's most expensive run (most samples, then the lowest "
      "anti-aliasing threshold, then the longest time)");
  if (any_prefix)
    result.notes.push_back(
        "sample sweeps of engines that render sample ranges are one render: buckets end at "
        "every swept count and the film keeps each prefix, which is the image of a render with "
        "that many samples (no re-rendering); a prefix's wall and CPU seconds are derived: the "
        "whole render's seconds times the share of its bucket seconds spent on the prefix's "
        "buckets");
  if (!result.exported_pov.empty())
    result.notes.push_back("POV-Ray and the built-in engine rendered " + result.exported_pov +
                           ", the export of Blender's render_povray add-on" +
                           (options.no_radiosity ? " (radiosity off in the exporter)" : ""));
  try {
    compute_metrics(result, dir);
    mark_pareto(result);
    auto files = write_compare_report(result, dir);
    for (auto& line : summary_lines(result)) std::printf("%s\n", line.c_str());
    for (auto& f : files) std::printf("wrote %s\n", f.c_str());
  } catch (const Error& e) {
    std::fprintf(stderr, "dispatcher: error: %s\n", e.what());
    return 1;
  }
  bool any_ok = std::any_of(result.rows.begin(), result.rows.end(), [](auto& r) { return r.ok; });
  return any_ok ? 0 : 1;
}

}  // namespace dispatcher
