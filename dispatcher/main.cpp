// dispatcher: renders a frame, or many, across MPI ranks.
//   dispatcher render SCENE_OR_JOB [options]
//   dispatcher compare SCENE_OR_JOB --engines A,B [--sweep ENGINE.KEY=V1,V2]... -o DIR
#include "dispatcher/compare/compare.h"
#include "dispatcher/core/oiio_module.h"
#include "dispatcher/mpi/launch_check.h"
#include "dispatcher/run/job.h"
#include "dispatcher/run/rank_zero.h"
#include "dispatcher/run/render_run.h"
#include "dispatcher/simulate/simulate.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <sstream>

using namespace dispatcher;

namespace {

std::string dashed(std::string key) {
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

std::string engine_keys_help() {
  std::string out =
      "\nEngine keys (tables [builtin], [povray], [blender] of a job file, or --set "
      "ENGINE.KEY=VALUE):\n";
  for (auto& e : engine_names()) {
    out += "  [" + e + "]\n";
    for (auto& spec : engine_options(e)) {
      std::string def = std::visit(
          [](auto& v) -> std::string {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, bool>)
              return v ? "true" : "false";
            else if constexpr (std::is_same_v<T, std::string>)
              return "\"" + v + "\"";
            else if constexpr (std::is_same_v<T, std::vector<std::string>>)
              return "[]";
            else
              return fmt::format("{}", v);
          },
          spec.default_value);
      char line[512];
      std::snprintf(line, sizeof line, "    %-16s %s (default %s)\n", spec.key.c_str(),
                    spec.help.c_str(), def.c_str());
      out += line;
    }
  }
  out += "\nRanks read the scene from its path: on a cluster it must be on a shared file system.\n";
  return out;
}

int render(const std::string& input, const std::vector<Setting>& settings,
           const Communicator& world) {
  const int rank = world.rank();
  RenderRequest request;
  request.input = input;
  request.settings = settings;
  RenderOutcome out = render_job(request, world);
  if (out.code != 0 && rank == 0)
    std::fprintf(stderr, "dispatcher: error: %s\n", out.error.c_str());
  if (out.abandon_mpi) {  // finalizing MPI would wait for the dead rank forever (ENGINE-FACTS)
    std::fflush(stdout);
    std::fflush(stderr);
    _exit(rank == 0 ? out.code : 0);
  }
  return rank == 0 ? out.code : 0;
}

// The job keys as options of a subcommand; `values` and `options` are filled as CLI11 parses.
// `skip`: keys the subcommand does not take (or takes in its own way).
struct JobOptions {
  std::map<std::string, std::string> values;
  std::map<std::string, CLI::Option*> options;
  std::vector<std::string> sets;
  bool report = true, trust = false, resume = false, fresh = false, journal = true, stage = false;
  CLI::Option* report_flag = nullptr;
  CLI::Option* trust_flag = nullptr;
  CLI::Option* resume_flag = nullptr;
  CLI::Option* fresh_flag = nullptr;
  CLI::Option* journal_flag = nullptr;
  CLI::Option* stage_flag = nullptr;

  void add_to(CLI::App* cmd, const std::vector<std::string>& skip) {
    for (auto& k : job_keys()) {
      if (k.key == "scene" || k.key == "report" || k.key == "trust_scene" || k.key == "resume" ||
          k.key == "fresh" || k.key == "journal" || k.key == "stage")
        continue;
      if (std::find(skip.begin(), skip.end(), k.key) != skip.end()) continue;
      std::string names = "--" + dashed(k.key);
      if (k.key == "output") names = "-o," + names;
      std::string help =
          k.help + (k.default_text.empty() ? "" : " [default: " + k.default_text + "]");
      options[k.key] = cmd->add_option(names, values[k.key], help)->type_name(k.value_name);
    }
    if (std::find(skip.begin(), skip.end(), "report") == skip.end())
      report_flag =
          cmd->add_flag("--report,!--no-report", report, "write the report and maps [default: on]");
    trust_flag = cmd->add_flag(
        "--trust-scene", trust,
        "let the scene run scripts stored in it (Blender); your decision, off by default");
    resume_flag = cmd->add_flag("--resume", resume,
                                "finish an interrupted job: render only what its journal lacks");
    fresh_flag =
        cmd->add_flag("--fresh", fresh, "discard the journal of an earlier run of the job");
    journal_flag = cmd->add_flag("--journal,!--no-journal", journal,
                                 "keep finished buckets in <output>.journal [default: on]");
    stage_flag = cmd->add_flag("--stage,!--no-stage", stage,
                               "send the scene's files to every host / to none [default: to "
                               "hosts whose ranks cannot read the scene]");
    cmd->add_option("--set", sets, "set any key, ENGINE.KEY=VALUE for an engine's key (repeatable)")
        ->type_name("KEY=VALUE");
  }

  // The settings given, in the order that makes the command line win. Throws Error.
  std::vector<Setting> settings() const {
    std::vector<Setting> out;
    for (auto& s : sets) {
      auto eq = s.find('=');
      if (eq == std::string::npos || eq == 0)
        throw Error("command line (--set " + s + "): expected KEY=VALUE");
      std::string key = s.substr(0, eq);
      std::replace(key.begin(), key.end(), '-', '_');
      out.push_back({key, s.substr(eq + 1), "command line (--set " + s + ")"});
    }
    for (auto& [key, opt] : options)
      if (opt->count())
        out.push_back({key, values.at(key), "command line (--" + dashed(key) + ")"});
    if (trust_flag->count()) out.push_back({"trust_scene", "true", "command line (--trust-scene)"});
    if (resume_flag->count()) out.push_back({"resume", "true", "command line (--resume)"});
    if (fresh_flag->count()) out.push_back({"fresh", "true", "command line (--fresh)"});
    if (journal_flag->count())
      out.push_back({"journal", journal ? "true" : "false", "command line (--journal)"});
    if (stage_flag->count())
      out.push_back({"stage", stage ? "true" : "false",
                     stage ? "command line (--stage)" : "command line (--no-stage)"});
    if (report_flag && report_flag->count())
      out.push_back({"report", report ? "true" : "false", "command line (--report)"});
    return out;
  }
};

}  // namespace

int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  const Communicator world = Communicator::world();
  const int rank = world.rank();

  CLI::App app{
      "dispatcher: renders a frame, or many, across MPI ranks.\n"
      "Run it alone, or under mpirun: rank 0 hands out buckets, the others render them."};
  app.require_subcommand(1);
  auto* cmd = app.add_subcommand("render", "render a scene (.pov) or a job file (.toml)");
  std::string input;
  cmd->add_option("SCENE_OR_JOB", input, "a scene file, or a .toml job file")->required();
  JobOptions render_options;
  render_options.add_to(cmd, {});
  cmd->footer(engine_keys_help());

  auto* cmp = app.add_subcommand(
      "compare", "render one scene with several engines and settings; time against error");
  CompareOptions compare;
  std::string compare_input, engines, dir;
  cmp->add_option("SCENE_OR_JOB", compare_input, "a scene (.pov, .blend) or a .toml job file")
      ->required();
  cmp->add_option("--engines", engines, "engines to compare, e.g. builtin,povray,blender")
      ->required()
      ->type_name("LIST");
  cmp->add_option("--sweep", compare.sweeps,
                  "ENGINE.KEY=V1,V2,...: one run per value (repeatable; several keys of one "
                  "engine give every combination); builtin.spp and blender.samples render once "
                  "and keep every prefix")
      ->type_name("ENGINE.KEY=LIST");
  cmp->add_option("--reference", compare.reference,
                  "ENGINE:KEY=V,...: the common reference render for cross-engine error "
                  "[default: the most expensive setting of the first engine]")
      ->type_name("ENGINE:SETTINGS");
  cmp->add_option("--target-rmse", compare.target_rmse,
                  "error each engine's cheapest setting must reach, against its own reference "
                  "[default: 1/255]")
      ->check(CLI::PositiveNumber);
  cmp->add_option("-o,--output", dir, "directory for the images and the report")->required();
  JobOptions compare_options;
  compare_options.add_to(cmp, {"output", "engine", "report", "serve"});
  cmp->footer(engine_keys_help());
  auto* sim = app.add_subcommand(
      "simulate", "replay a report's recorded costs over the real master for another cluster");
  SimulateOptions simulate_options;
  std::string speeds;
  sim->add_option("REPORT", simulate_options.report, "a report (<output>.report.json)")->required();
  sim->add_option("--ranks", simulate_options.ranks, "worker ranks [default: as recorded]");
  sim->add_option("--speeds", speeds, "relative speed per worker rank, e.g. 1,0.5,2")
      ->type_name("LIST");
  sim->add_option("--bucket", simulate_options.bucket,
                  "tiles, samples, frames [default: as recorded]");
  sim->add_option("--bucket-size", simulate_options.bucket_size, "[default: as recorded]");
  sim->add_option("--width", simulate_options.width, "pixels; costs scale [default: as recorded]");
  sim->add_option("--height", simulate_options.height, "pixels [default: as recorded]");
  sim->add_option("--prefetch", simulate_options.prefetch, "[default: as recorded]");
  sim->add_option("--latency", simulate_options.latency, "seconds per message [default: 5e-5]");
  sim->add_option("--bandwidth", simulate_options.bandwidth, "bytes per second [default: 1e9]");
  sim->add_option("--master-cost", simulate_options.master_cost,
                  "the master's seconds per message [default: 2e-5]");
  sim->add_option("--startup", simulate_options.startup,
                  "engine start-up per rank, seconds [default: as recorded]");
  sim->add_option("--per-bucket", simulate_options.per_bucket,
                  "engine overhead per bucket, seconds");
  sim->add_option("--schedule", simulate_options.schedule,
                  "sequential, cost, split, duplicate [default: as recorded]");
  sim->add_option("--report-out", simulate_options.report_out,
                  "write the simulated run's report and charts as <PATH>.report.json, ...");
  sim->add_flag("--json", simulate_options.json, "print JSON (makespan_seconds, efficiency, ...)");
  sim->add_option("--cost-noise", simulate_options.cost_noise,
                  "run-to-run noise: each bucket's cost times a log-normal factor of this sigma "
                  "[default: 0, the recorded costs]");
  sim->add_option("--replays", simulate_options.replays,
                  "replays with fresh noise; the result is the median one [default: 1]");
  sim->add_option("--seed", simulate_options.seed, "the noise's seed [default: 1]");
  AdviseOptions advise;
  bool advising = false;
  std::string ranks_range, sizes, schedules;
  sim->add_flag("--advise", advising,
                "sweep rank counts, bucket sizes and schedules: the best settings, the rank count "
                "past which efficiency falls under --threshold, a plot (PNG) and a page (HTML)");
  sim->add_option("--ranks-range", ranks_range, "with --advise: rank counts A-B [default: 16-4096]")
      ->type_name("A-B");
  sim->add_option("--bucket-sizes", sizes, "with --advise: sizes to try [default: 16,32,64,128]")
      ->type_name("LIST");
  sim->add_option("--schedules", schedules, "with --advise: schedules to try [default: all]")
      ->type_name("LIST");
  sim->add_option("--threshold", advise.threshold, "with --advise: efficiency [default: 0.9]");
  sim->add_option("--advice-out", advise.out,
                  "with --advise: <PATH>.png and <PATH>.html [default: beside the report]");
  app.footer("Run 'dispatcher render --help' for every key.");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = 0;
    if (rank == 0)
      code = app.exit(e);
    else
      code = e.get_exit_code();
    return code == 0 ? 0 : 2;
  }

  // Simulate and compare are in the OpenImageIO module: its load overlaps what comes first (a
  // render loads it only when the job needs it, run/rank_zero.h).
  if (rank == 0 && !cmd->parsed()) preload_oiio_module();
  int rc = 0;
  try {
    if (cmd->parsed()) {
      rc = render(input, render_options.settings(), world);
    } else if (sim->parsed()) {
      for (auto& v : split_list(speeds)) {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (*end || !(x > 0))
          throw Error("command line (--speeds): '" + v + "' is not a positive speed");
        simulate_options.speeds.push_back(x);
      }
      if (advising) {
        if (!ranks_range.empty()) {
          char dash = 0;
          std::istringstream in(ranks_range);
          if (!(in >> advise.ranks_from >> dash >> advise.ranks_to) || dash != '-' || !in.eof())
            throw Error("command line (--ranks-range): '" + ranks_range + "' is not A-B");
        }
        for (auto& v : split_list(sizes)) {
          char* end = nullptr;
          const long x = std::strtol(v.c_str(), &end, 10);
          if (*end || x < 1)
            throw Error("command line (--bucket-sizes): '" + v + "' is not a size");
          advise.sizes.push_back(int(x));
        }
        advise.schedules = split_list(schedules);
        for (auto& p : advise.schedules)
          if (SchedulePolicy x; !parse_policy(p, x))
            throw Error("command line (--schedules): '" + p +
                        "' is not sequential, cost, split or duplicate");
        advise.base = simulate_options;
      }
      rc = rank != 0  ? 0
           : advising ? oiio_side().advise(advise)
                      : oiio_side().simulate(simulate_options);
    } else {
      compare.input = compare_input;
      compare.dir = dir;
      compare.settings = compare_options.settings();
      compare.engines = split_list(engines);
      rc = oiio_side().compare(compare, world);
    }
  } catch (const Error& e) {  // the same on every rank: the command line is the same
    if (rank == 0) std::fprintf(stderr, "dispatcher: error: %s\n", e.what());
    rc = 2;
  } catch (const std::exception& e) {  // a file system or library error on the way
    std::fprintf(stderr, "dispatcher: error: rank %d: %s\n", rank, e.what());
    rc = 1;
  }
  return rc;
}
