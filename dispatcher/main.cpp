// dispatcher: renders a frame, or many, across MPI ranks.
//   dispatcher render SCENE_OR_JOB [options]
#include "dispatcher/film.h"
#include "dispatcher/job.h"
#include "dispatcher/local_link.h"
#include "dispatcher/master.h"
#include "dispatcher/mpi_link.h"
#include "dispatcher/partition.h"
#include "dispatcher/progress.h"
#include "dispatcher/worker.h"

#include <CLI/CLI.hpp>
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <thread>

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

// Threads per rank when the job says 0: the host's cores shared among the ranks that render.
int auto_threads(MPI_Comm world) {
  int rank = 0, size = 1;
  MPI_Comm_rank(world, &rank);
  MPI_Comm_size(world, &size);
  MPI_Comm local;
  MPI_Comm_split_type(world, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &local);
  int local_size = 1;
  MPI_Comm_size(local, &local_size);
  MPI_Group world_group, local_group;
  MPI_Comm_group(world, &world_group);
  MPI_Comm_group(local, &local_group);
  int zero = 0, master_here = MPI_UNDEFINED;
  MPI_Group_translate_ranks(world_group, 1, &zero, local_group, &master_here);
  MPI_Group_free(&world_group);
  MPI_Group_free(&local_group);
  MPI_Comm_free(&local);
  int renderers = local_size - (size > 1 && master_here != MPI_UNDEFINED ? 1 : 0);
  int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, cores / std::max(1, renderers));
}

int render(const std::string& input, const std::vector<Setting>& settings) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  auto say_error = [&](const std::string& what) {
    if (rank == 0) std::fprintf(stderr, "dispatcher: error: %s\n", what.c_str());
  };

  // Every rank reads the same job; only rank 0 speaks. Rank 0 alone checks the output path.
  Job job;
  Partition part;
  std::unique_ptr<Engine> engine;
  std::string error;
  try {
    job = load_job(input, settings);
    check_engine_installed(job.engine);
    engine = make_engine(job.engine);
    if (rank == 0)
      for (int f : job.frames) check_output(job.output_for_frame(f), "output");
  } catch (const Error& e) {
    error = e.what();
  }
  int bad = !error.empty();
  MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (bad) {
    say_error(error.empty() ? "the job is invalid" : error);
    return 2;
  }

  EngineJob ej;
  ej.scene = job.scene;
  ej.width = job.width, ej.height = job.height;
  ej.spp = job.spp;
  ej.seed = job.seed;
  ej.threads = job.threads > 0 ? job.threads : auto_threads(MPI_COMM_WORLD);
  ej.options = job.engine_options;
  ej.bit_depth = job.bit_depth;
  ej.bucket_timeout = job.bucket_timeout;
  ej.trust_scene = job.trust_scene;
  if (job.frames_from_scene) {  // rank 0 asks the engine, everyone gets the answer
    std::vector<int> frames;
    std::string why;
    if (rank == 0) try {
        frames = engine->scene_frames(ej);
        if (frames.empty()) why = "key 'frames': the scene names no frames";
      } catch (const Error& e) {
        why = e.what();
      }
    int n = why.empty() ? int(frames.size()) : -1;
    MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (n < 0) {
      say_error(why);
      return 2;
    }
    frames.resize(size_t(n));
    MPI_Bcast(frames.data(), n, MPI_INT, 0, MPI_COMM_WORLD);
    job.frames = frames;
    job.name_frames();
  }
  ej.frames = job.frames;
  ej.output = job.output;
  try {
    part = partition(job, engine->capabilities(ej));
  } catch (const Error& e) {
    say_error(e.what());
    return 2;
  }
  if (rank == 0 && job.bucket != BucketKind::Samples && job.bucket_size > 0 &&
      part.tile_size != job.bucket_size)
    std::fprintf(stderr, "dispatcher: tiles of %d px (the engine's grid), %d asked for\n",
                 part.tile_size, job.bucket_size);
  if (rank == 0) job.threads = ej.threads;

  MPI_Barrier(MPI_COMM_WORLD);
  const double epoch = now_seconds();
  if (rank != 0) {
    run_mpi_worker(*engine, ej, MPI_COMM_WORLD, epoch);
    return 0;
  }
  try {
    std::unique_ptr<Link> link;
    if (size == 1) link = std::make_unique<LocalLink>(*engine, ej, epoch);
    else link = std::make_unique<MpiLink>(MPI_COMM_WORLD);
    RunReport report = run_master(job, part, *link, size, epoch);
    for (auto& o : report.outputs) std::printf("image: %s\n", o.c_str());
    if (job.report) {
      auto files = write_report(report);
      std::printf("report: %s\n", files.front().c_str());
    }
    std::fprintf(stderr, "%zu buckets on %d rank%s in %.2fs (master CPU %.1f%% of wall)\n",
                 part.buckets.size(), size, size > 1 ? "s" : "", report.wall_seconds,
                 100.0 * report.master_cpu_seconds / std::max(1e-9, report.wall_seconds));
  } catch (const Error& e) {
    say_error(e.what());
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Started without mpirun: a singleton that needs no daemon (nor ssh) to start.
  if (!std::getenv("OMPI_COMM_WORLD_SIZE") && !std::getenv("PMIX_RANK"))
    setenv("OMPI_MCA_ess_singleton_isolated", "1", 0);
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);

  CLI::App app{"dispatcher: renders a frame, or many, across MPI ranks.\n"
               "Run it alone, or under mpirun: rank 0 hands out buckets, the others render them."};
  app.require_subcommand(1);
  auto* cmd = app.add_subcommand("render", "render a scene (.pov) or a job file (.toml)");
  std::string input;
  cmd->add_option("SCENE_OR_JOB", input, "a scene file, or a .toml job file")->required();

  std::vector<std::pair<std::string, std::string>> given;  // key, value
  std::map<std::string, std::string> values;
  std::map<std::string, CLI::Option*> options;
  for (auto& k : job_keys()) {
    if (k.key == "scene" || k.key == "report" || k.key == "trust_scene") continue;
    std::string names = "--" + dashed(k.key);
    if (k.key == "output") names = "-o," + names;
    std::string help = k.help + (k.default_text.empty() ? "" : " [default: " + k.default_text + "]");
    options[k.key] = cmd->add_option(names, values[k.key], help)->type_name(k.value_name);
  }
  bool report = true;
  auto* report_flag =
      cmd->add_flag("--report,!--no-report", report, "write the report and maps [default: on]");
  bool trust = false;
  auto* trust_flag = cmd->add_flag(
      "--trust-scene", trust,
      "let the scene run scripts stored in it (Blender); your decision, off by default");
  std::vector<std::string> sets;
  cmd->add_option("--set", sets, "set any key, ENGINE.KEY=VALUE for an engine's key (repeatable)")
      ->type_name("KEY=VALUE");
  cmd->footer(engine_keys_help());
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

  std::vector<Setting> settings;
  for (auto& s : sets) {
    auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) {
      if (rank == 0)
        std::fprintf(stderr, "dispatcher: error: command line (--set %s): expected KEY=VALUE\n",
                     s.c_str());
      MPI_Finalize();
      return 2;
    }
    std::string key = s.substr(0, eq);
    std::replace(key.begin(), key.end(), '-', '_');
    settings.push_back({key, s.substr(eq + 1), "command line (--set " + s + ")"});
  }
  for (auto& [key, opt] : options)
    if (opt->count())
      settings.push_back({key, values[key], "command line (--" + dashed(key) + ")"});
  if (trust_flag->count()) settings.push_back({"trust_scene", "true", "command line (--trust-scene)"});
  if (report_flag->count())
    settings.push_back({"report", report ? "true" : "false", "command line (--report)"});

  int rc = render(input, settings);
  MPI_Finalize();
  return rc;
}
