// dispatcher: renders a frame, or many, across MPI ranks.
//   dispatcher render SCENE_OR_JOB [options]
//   dispatcher compare SCENE_OR_JOB --engines A,B [--sweep ENGINE.KEY=V1,V2]... -o DIR
#include "dispatcher/compare/compare.h"
#include "dispatcher/mpi/launch_check.h"
#include "dispatcher/run/job.h"
#include "dispatcher/run/render_run.h"

#include <CLI/CLI.hpp>
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>

using namespace dispatcher;

namespace {

std::string dashed(std::string key) {
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

std::string engine_keys_help() {
  std::string out = "\nEngine keys (tables [builtin], [povray], [blender] of a job file, or --set ENGINE.KEY=VALUE):\n";
  for (auto& e : engine_names()) {
    out += "  [" + e + "]\n";
    for (auto& spec : engine_options(e)) {
      std::string def = std::visit(
          [](auto& v) -> std::string {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, bool>) return v ? "true" : "false";
            else if constexpr (std::is_same_v<T, std::string>) return "\"" + v + "\"";
            else if constexpr (std::is_same_v<T, std::vector<std::string>>) return "[]";
            else return std::to_string(v);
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

int render(const std::string& input, const std::vector<Setting>& settings) {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  RenderRequest request;
  request.input = input;
  request.settings = settings;
  RenderOutcome out = render_job(request, MPI_COMM_WORLD);
  if (out.code != 0 && rank == 0) std::fprintf(stderr, "dispatcher: error: %s\n", out.error.c_str());
  return rank == 0 ? out.code : 0;
}

// The job keys as options of a subcommand; `values` and `options` are filled as CLI11 parses.
// `skip`: keys the subcommand does not take (or takes in its own way).
struct JobOptions {
  std::map<std::string, std::string> values;
  std::map<std::string, CLI::Option*> options;
  std::vector<std::string> sets;
  bool report = true, trust = false;
  CLI::Option* report_flag = nullptr;
  CLI::Option* trust_flag = nullptr;

  void add_to(CLI::App* cmd, const std::vector<std::string>& skip) {
    for (auto& k : job_keys()) {
      if (k.key == "scene" || k.key == "report" || k.key == "trust_scene") continue;
      if (std::find(skip.begin(), skip.end(), k.key) != skip.end()) continue;
      std::string names = "--" + dashed(k.key);
      if (k.key == "output") names = "-o," + names;
      std::string help = k.help + (k.default_text.empty() ? "" : " [default: " + k.default_text + "]");
      options[k.key] = cmd->add_option(names, values[k.key], help)->type_name(k.value_name);
    }
    if (std::find(skip.begin(), skip.end(), "report") == skip.end())
      report_flag =
          cmd->add_flag("--report,!--no-report", report, "write the report and maps [default: on]");
    trust_flag = cmd->add_flag(
        "--trust-scene", trust,
        "let the scene run scripts stored in it (Blender); your decision, off by default");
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
    if (report_flag && report_flag->count())
      out.push_back({"report", report ? "true" : "false", "command line (--report)"});
    return out;
  }
};

}  // namespace

int main(int argc, char** argv) {
  int rank = init_mpi(&argc, &argv);  // also refuses a launch that would make singletons

  CLI::App app{"dispatcher: renders a frame, or many, across MPI ranks.\n"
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
  cmp->add_flag("--no-radiosity", compare.no_radiosity,
                "a .blend's POV-Ray export without radiosity (the built-in engine has none)");
  cmp->add_option("-o,--output", dir, "directory for the images and the report")->required();
  JobOptions compare_options;
  compare_options.add_to(cmp, {"output", "engine", "report"});
  cmp->footer(engine_keys_help());
  app.footer("Run 'dispatcher render --help' for every key.");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = 0;
    if (rank == 0) code = app.exit(e);
    else code = e.get_exit_code();
    MPI_Finalize();
    return code == 0 ? 0 : 2;
  }

  int rc = 0;
  try {
    if (cmd->parsed()) {
      rc = render(input, render_options.settings());
    } else {
      compare.input = compare_input;
      compare.dir = dir;
      compare.settings = compare_options.settings();
      compare.engines = split_list(engines);
      rc = run_compare(compare, MPI_COMM_WORLD);
    }
  } catch (const Error& e) {  // the same on every rank: the command line is the same
    if (rank == 0) std::fprintf(stderr, "dispatcher: error: %s\n", e.what());
    rc = 2;
  }
  MPI_Finalize();
  return rc;
}
