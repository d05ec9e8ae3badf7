#include "dispatcher/compare/compare.h"

#include "adapters/blender/blend_export.h"
#include "dispatcher/core/files.h"
#include "dispatcher/run/film.h"
#include "dispatcher/run/render_run.h"
#include "dispatcher/run/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

// The message of rank 0 on every rank; throws it when it is not empty.
void throw_if_rank0_failed(std::string error, const Communicator& comm) {
  comm.broadcast(error);
  if (!error.empty()) throw Error(error);
}

std::string file_safe(const std::string& s) {
  std::string out;
  for (char c : s)
    out += std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' ? c : '-';
  return out;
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

// Every engine named is one of this build, and named once.
void check_engines(const std::vector<std::string>& engines) {
  if (engines.empty()) throw Error("command line (--engines): no engines given");
  for (auto& e : engines) {
    if (std::find(engine_names().begin(), engine_names().end(), e) == engine_names().end())
      throw Error("command line (--engines): '" + e + "' is not an engine of this build" +
                  suggestion(e, engine_names()));
    if (std::count(engines.begin(), engines.end(), e) > 1)
      throw Error("command line (--engines): '" + e + "' is listed twice");
  }
}

// What scene is it? A job file names one; its other keys apply to every run.
Job probe_job(const CompareOptions& options) {
  Job probe = load_job(options.input, options.settings);
  if (probe.frames.size() != 1 || probe.frames_from_scene)
    throw Error("key 'frames': compare renders one frame (give a single frame number)");
  return probe;
}

// DIR/images, made by rank 0; its failure is every rank's.
void make_output_dir(const fs::path& dir, int rank, const Communicator& comm) {
  std::string error;
  if (rank == 0) {
    std::error_code ec;
    fs::create_directories(dir / "images", ec);
    if (ec)
      error = "command line (-o): cannot make the directory " + dir.string() + ": " + ec.message();
  }
  throw_if_rank0_failed(error, comm);
}

// Per engine, the scene it renders or why it cannot take the scene.
struct EngineInputs {
  std::map<std::string, fs::path> scenes;
  std::map<std::string, std::string> refusals;
  std::string exported_pov;  // a .blend's POV-Ray export, relative to DIR
  // Rank 0, per engine: what its scene lost on the way (the export's notes).
  std::map<std::string, std::vector<std::string>> notes;
  // Per engine: the scene's own render settings that the export carried (before the command
  // line's, which win).
  std::map<std::string, std::vector<Setting>> settings;
};

EngineInputs engine_inputs(const CompareOptions& options, const Job& probe, const fs::path& dir,
                           int rank, const Communicator& comm) {
  const std::string ext = lower_extension(probe.scene);
  EngineInputs in;
  auto wants = [&](const std::string& e) {
    return std::find(options.engines.begin(), options.engines.end(), e) != options.engines.end();
  };
  if (ext == ".blend") {
    if (wants("blender")) in.scenes["blender"] = probe.scene;
    if (wants("povray") || wants("builtin")) {
      // Rank 0 exports; every rank reads the file from DIR (a shared file system on a cluster).
      BlendExport request{probe.scene, dir,          probe.scene.stem().string(),
                          probe.width, probe.height, probe.trust_scene};
      std::string error;
      std::vector<std::string> notes;
      if (rank == 0) try {
          std::fprintf(stderr, "compare: exporting %s to POV-Ray inside Blender\n",
                       probe.scene.c_str());
          notes = export_blend_to_pov(request).notes;
        } catch (const Error& e) {
          error = e.what();
        }
      try {
        throw_if_rank0_failed(error, comm);
        fs::path pov = dir / (request.name + ".pov");
        in.exported_pov = pov.filename().string();
        for (auto e : {"povray", "builtin"})
          if (wants(e)) {
            in.scenes[e] = pov;
            for (auto& n : notes) in.notes[e].push_back("export: " + n);
          }
        // Each line KEY=VALUE, the key an engine's ("builtin.pixel_filter").
        for (const std::string& line : exported_settings(dir, request.name)) {
          const auto eq = line.find('=');
          const auto dot = line.find('.');
          if (eq == std::string::npos || dot == std::string::npos || dot > eq)
            throw Error(
                fmt::format("{}.settings.txt: '{}' is not ENGINE.KEY=VALUE", request.name, line));
          const std::string engine = line.substr(0, dot);
          if (wants(engine))
            in.settings[engine].push_back({line.substr(0, eq), line.substr(eq + 1),
                                           "the export of " + probe.scene.filename().string()});
        }
      } catch (const Error& e) {
        for (auto e2 : {"povray", "builtin"})
          if (wants(e2)) in.refusals[e2] = e.what();
      }
    }
  } else if (ext == ".pov") {
    for (auto e : {"povray", "builtin"})
      if (wants(e)) in.scenes[e] = probe.scene;
    if (wants("blender"))
      in.refusals["blender"] = "Blender renders .blend scenes; there is no Blender form of a .pov";
  } else {
    throw Error(probe.scene.string() + ": compare takes .pov and .blend scenes");
  }
  return in;
}

// The file-safe name of a run's render: engine and swept values (without the swept sample
// count of a prefix sweep, whose rows add their own).
std::string run_id(const PlannedRender& p) {
  std::string id = (p.common_reference ? "reference_" : "") + p.engine;
  for (size_t j = p.prefix_samples.empty() ? 0 : 1; j < p.shown.size(); ++j)
    id += "_" + file_safe(p.shown[j].first + "-" + p.shown[j].second);
  if (p.shown.empty()) id += "_defaults";
  return id;
}

// The row of a run before it renders.
CompareRow planned_row(const PlannedRender& p) {
  CompareRow row;
  row.engine = p.engine;
  row.common_reference = p.common_reference;
  row.samples = p.spp;
  row.id = run_id(p);
  if (!p.prefix_samples.empty())
    row.id += "_" + file_safe(p.shown[0].first + "-" + p.shown[0].second);
  row.settings = shown_settings(p.shown);
  return row;
}

// An ordinary render of the run's settings over the common ones, into DIR/images.
RenderRequest render_request(const CompareOptions& options, const PlannedRender& p,
                             const fs::path& dir, const Job& probe, const EngineInputs& in) {
  RenderRequest request;
  request.input = p.input;
  // One size, sample count and frame for every engine (a .blend would give Blender its own),
  // and every image sRGB-encoded, so that errors compare rendering, not view transforms.
  const std::map<std::string, int> pinned{{"width", probe.width},
                                          {"height", probe.height},
                                          {"spp", probe.spp},
                                          {"bit_depth", probe.bit_depth}};
  for (auto& [key, value] : pinned)
    if (!probe.is_set(key))
      request.settings.push_back(
          {key, std::to_string(value), "compare (the same for every engine)"});
  if (!probe.is_set("frames"))
    request.settings.push_back(
        {"frames", std::to_string(probe.frames.front()), "compare (the same for every engine)"});
  request.settings.push_back(
      {"blender.color_management", "srgb", "compare (sRGB for every engine)"});
  if (auto s = in.settings.find(p.engine); s != in.settings.end())
    request.settings.insert(request.settings.end(), s->second.begin(), s->second.end());
  request.settings.insert(request.settings.end(), options.settings.begin(), options.settings.end());
  request.settings.push_back({"engine", p.engine, "command line (--engines)"});
  request.settings.insert(request.settings.end(), p.settings.begin(), p.settings.end());
  request.settings.push_back(
      {"output", (dir / "images" / (run_id(p) + ".png")).string(), "compare"});
  request.settings.push_back({"report", "false", "compare"});
  request.settings.push_back({"journal", "false", "compare"});
  request.prefix_samples = p.prefix_samples;
  request.verbose = false;
  return request;
}

// Rank 0: the rows of a finished run (its error when it failed). True when they are prefixes.
bool add_rows(CompareResult& result, const PlannedRender& p, CompareRow row,
              const RenderOutcome& out, const fs::path& dir) {
  if (out.code != 0) {
    row.error = out.error;
    std::fprintf(stderr, "compare: %s %s: %s\n", p.engine.c_str(), row.settings.c_str(),
                 row.error.c_str());
    result.rows.push_back(row);
    return false;
  }
  try {  // rank 0 alone from here: an error must not leave the others in the next run
    auto rows = rows_of_run(p, row, out, dir);
    result.rows.insert(result.rows.end(), rows.begin(), rows.end());
    return !p.prefix_samples.empty();
  } catch (const Error& e) {
    row.error = e.what();
    result.rows.push_back(row);
    return false;
  }
}

// How the numbers were made, for the page.
void add_notes(CompareResult& result, bool any_prefix) {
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
                           ", the scene exported inside Blender (blend_to_scene.py); their rows "
                           "list what it could not carry (" +
                           fs::path(result.exported_pov).stem().string() + ".notes.txt)");
}

// Error against the references, then each engine's Pareto front.
void measure(CompareResult& result, const fs::path& dir) {
  compute_metrics(result, dir);
  mark_pareto(result);
}

// Each engine's cheapest setting within the target and the ratio of times, then the files.
void print_trade(const CompareResult& result, const std::vector<std::string>& files) {
  for (auto& line : summary_lines(result)) std::printf("%s\n", line.c_str());
  for (auto& f : files) std::printf("wrote %s\n", f.c_str());
}

}  // namespace

int run_compare(const CompareOptions& options, const Communicator& comm) {
  const int rank = comm.rank();
  check_engines(options.engines);
  const Job probe = probe_job(options);
  const fs::path dir = fs::absolute(options.dir);
  make_output_dir(dir, rank, comm);

  CompareResult result;
  result.scene = probe.scene.string();
  result.width = probe.width, result.height = probe.height;
  result.target_rmse = options.target_rmse;
  result.engines = options.engines;
  // Plan: the scene each engine takes, then every run (the same list on every rank).
  const EngineInputs inputs = engine_inputs(options, probe, dir, rank, comm);
  result.exported_pov = inputs.exported_pov;
  const std::vector<PlannedRender> plan = make_plan(options, inputs.refusals, inputs.scenes);

  // Run each as an ordinary render over all ranks; rank 0 keeps its rows.
  bool any_prefix = false;
  for (size_t i = 0; i < plan.size(); ++i) {
    const PlannedRender& p = plan[i];
    if (rank == 0)
      std::fprintf(stderr, "compare: run %zu of %zu: %s %s%s\n", i + 1, plan.size(),
                   p.engine.c_str(), shown_settings(p.shown).c_str(),
                   p.prefix_samples.empty() ? "" : " (one render, every prefix kept)");
    CompareRow row = planned_row(p);
    if (auto n = inputs.notes.find(p.engine); n != inputs.notes.end()) row.notes = n->second;
    if (!p.refusal.empty()) {
      row.error = p.refusal;
      if (rank == 0) std::fprintf(stderr, "compare: %s: %s\n", p.engine.c_str(), row.error.c_str());
      result.rows.push_back(row);
      continue;
    }
    RenderRequest request = render_request(options, p, dir, probe, inputs);
    // A communicator of its own: nothing of one run reaches the next.
    RenderOutcome out = render_job(request, comm.duplicate());
    if (rank != 0) continue;
    any_prefix |= add_rows(result, p, row, out, dir);
  }
  if (rank != 0) return 0;

  add_notes(result, any_prefix);
  try {
    measure(result, dir);
    const std::vector<std::string> files = write_compare_report(result, dir);
    print_trade(result, files);
  } catch (const Error& e) {
    std::fprintf(stderr, "dispatcher: error: %s\n", e.what());
    return 1;
  }
  bool any_ok = std::any_of(result.rows.begin(), result.rows.end(), [](auto& r) { return r.ok; });
  return any_ok ? 0 : 1;
}

}  // namespace dispatcher
