#include "dispatcher/run/render_run.h"

#include "dispatcher/core/clock.h"
#include "dispatcher/core/files.h"
#include "dispatcher/core/oiio_module.h"
#include "dispatcher/run/partition.h"
#include "dispatcher/run/rank_zero.h"
#include "dispatcher/run/scene_defaults.h"
#include "dispatcher/run/staging.h"
#include "dispatcher/run/worker.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <thread>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

int host_cores() { return int(std::max(1u, std::thread::hardware_concurrency())); }

RenderOutcome failed(int code, const std::string& why) {
  RenderOutcome out;
  out.code = code;
  out.error = why;
  return out;
}

// Rank 0's code and message, on every rank.
void share_outcome(RenderOutcome& out, const Communicator& comm) {
  comm.broadcast(out.code);
  comm.broadcast(out.error);
}

// Emulated speeds (a benchmarking aid): one per worker rank; the common factor F makes the
// ranks' CPU demand, sum(speed) / F cores, fit this host's cores, so that contention does
// not decide the result. Throws Error.
Pacing emulation(const Job& job, const Communicator& comm) {
  if (job.emulate_speeds.empty()) return {};
  const int workers = std::max(1, comm.size() - 1);
  if (int(job.emulate_speeds.size()) != workers)
    throw Error(
        fmt::format("key 'emulate_speeds': {} speed(s) for {} worker rank(s); give one "
                    "per worker rank, in rank order",
                    job.emulate_speeds.size(), workers));
  double sum = 0;
  for (double v : job.emulate_speeds) sum += v;
  const int cores = host_cores();  // the master waits without spinning: a few % of one core
  if (cores < 1) throw Error("key 'emulate_speeds': no core left for the workers");
  const double factor = job.emulate_factor > 0 ? job.emulate_factor : std::max(1.0, sum / cores);
  if (sum / factor > cores + 1e-9)
    throw Error(
        fmt::format("key 'emulate_factor': F = {} makes the ranks' CPU demand {:.2f} "
                    "cores (sum of speeds {} / F), more than this host's {}; F must be "
                    "at least {:.3f}",
                    factor, sum / factor, sum, cores, sum / cores));
  if (comm.rank() == 0)
    std::fprintf(stderr,
                 "dispatcher: emulated speeds: factor F = %.3f, CPU demand %.2f of %d "
                 "core(s)\n",
                 factor, sum / factor, cores);
  const int rank = std::max(0, comm.rank() - 1);
  return {factor, job.emulate_speeds[size_t(std::min(rank, workers - 1))]};
}

// Rank 0: the journal of an earlier run of this job, read back under --resume, refused
// without it (nothing is overwritten silently), discarded with --fresh; then opened for this
// run. Throws Error.
void open_journal(RenderSetup& s) {
  const Job& job = s.job;
  const fs::path path = job.journal_path();
  const nlohmann::json identity = job_identity(job);
  std::size_t keep = 0;
  if (fs::exists(path) && job.fresh) fs::remove(path);
  if (fs::exists(path)) {
    const Journal::Contents c = Journal::read(path);
    if (c.results.empty() && c.frames_written.empty()) {  // an earlier run finished nothing
      fs::remove(path);
      s.journal = std::make_unique<Journal>(path, identity, 0);
      return;
    }
    const std::string differs = identity_difference(c.identity, identity);
    if (!differs.empty())
      throw Error(fmt::format("{}: a journal of another job ({}); --fresh discards it",
                              path.string(), differs));
    if (!job.resume)
      throw Error(
          fmt::format("{}: an earlier run of this job left {} finished bucket(s) here; "
                      "--resume finishes it, --fresh discards it",
                      path.string(), c.results.size()));
    s.resumed = c.results;
    for (int f : c.frames_written)
      if (fs::exists(job.output_for_frame(f))) s.frames_done.push_back(f);
    keep = c.good_bytes;
    std::fprintf(stderr, "dispatcher: resuming from %s: %zu bucket(s)%s, %zu frame(s) written\n",
                 path.string().c_str(), c.results.size(),
                 c.torn ? " (a torn last record dropped)" : "", s.frames_done.size());
  } else if (job.resume) {
    std::fprintf(stderr, "dispatcher: no journal at %s: rendering everything\n",
                 path.string().c_str());
  }
  s.journal = std::make_unique<Journal>(path, identity, keep);
}

// Step 1, every rank: read the job and make the engine; rank 0 alone checks the output path.
// A problem seen anywhere stops every rank, with rank 0's message where only it saw one.
std::optional<RenderOutcome> load_everywhere(const RenderRequest& request, const Communicator& comm,
                                             RenderSetup& s) {
  std::string error;
  try {
    s.job = load_job(request.input, request.settings);
    check_engine_installed(s.job.engine);
    s.engine = make_engine(s.job.engine);
    s.pacing = emulation(s.job, comm);
    if (s.pacing.factor > 0 && s.job.threads == 0) s.job.threads = 1;  // one core's cost
    if (comm.rank() == 0) {
      for (int f : s.job.frames) check_output(s.job.output_for_frame(f), "output");
      // Loading OpenImageIO overlaps the next steps when the job surely needs it (step 4
      // knows the frames' channels and colour management, and loads it if they need it).
      if (job_needs_oiio(s.job, 3)) preload_oiio_module();
    }
  } catch (const std::exception& e) {
    error = e.what();
  }
  error = rank_error(comm, error);
  if (error.empty()) return std::nullopt;
  return failed(2, error);
}

// Step 2: threads per rank, and the keys the scene file fills (rank 0 asks the engine, everyone
// gets the answer).
std::optional<RenderOutcome> agree_on_scene(const RenderRequest& request, const Communicator& comm,
                                            RenderSetup& s) {
  const int threads = s.job.threads > 0
                          ? s.job.threads
                          : std::max(1, host_cores() / std::max(1, comm.renderers_on_this_host()));
  s.engine_job = engine_job(s.job, threads);
  // The keys the user left alone, from the scene file (Blender's resolution, samples, frames,
  // colour management): rank 0 asks the engine, everyone gets the same job.
  if (std::string why = adopt_scene_defaults(s.job, s.engine_job, *s.engine, comm, request.verbose);
      !why.empty())
    return failed(2, why);
  s.engine_job.frames = s.job.frames;
  s.engine_job.output = s.job.output;
  if (comm.rank() == 0) s.job.threads = s.engine_job.threads;
  return std::nullopt;
}

// Step 3, every rank alike: the partition is a pure function of the job.
std::optional<RenderOutcome> partition_everywhere(const RenderRequest& request,
                                                  const Communicator& comm, RenderSetup& s) {
  try {
    // The engine's measured defaults for the keys the user left alone.
    if (s.job.bucket == BucketKind::Tiles && request.prefix_samples.empty()) {
      const DispatchDefaults d =
          s.engine->dispatch_defaults(s.engine_job, std::max(1, comm.size() - 1));
      if (d.bucket_size > 0 && !s.job.is_set("bucket_size")) {
        s.job.bucket_size = d.bucket_size;
        s.job.from_engine["bucket_size"] = d.rule;
      }
      if (d.prefetch > 0 && !s.job.is_set("prefetch")) {
        s.job.prefetch = d.prefetch;
        s.job.from_engine["prefetch"] = d.rule;
      }
    }
    const Capabilities caps = s.engine->capabilities(s.engine_job);
    s.channels = caps.channels;
    s.partition = request.prefix_samples.empty()
                      ? partition(s.job, caps)
                      : prefix_partition(s.job, caps, request.prefix_samples);
  } catch (const Error& e) {
    return failed(2, e.what());
  }
  return std::nullopt;
}

// Step 4: rank 0 loads the OpenImageIO module if the job needs it (rank_zero.h), checks the
// scene's colour management, opens the journal (reading an earlier run's under --resume) and
// starts the live page; a refusal stops every rank.
std::optional<RenderOutcome> open_on_rank0(const Communicator& comm, RenderSetup& s) {
  std::string error;
  if (comm.rank() == 0) try {
      if (job_needs_oiio(s.job, s.channels)) oiio_side();  // loaded by now, or the run stops here
      if (s.job.display) oiio_side().check_display(*s.job.display);
      if (s.job.journal) open_journal(s);
      if (s.job.serve_port >= 0) s.live = oiio_side().serve(s.job, s.partition, comm.size());
    } catch (const std::exception& e) {
      error = e.what();
    }
  if (!comm.max(!error.empty())) return std::nullopt;
  RenderOutcome out = failed(2, error);
  share_outcome(out, comm);
  return out;
}

// Step 5: the engine's resources, built once on rank 0 (with all of this host's cores: the
// workers wait for them) and broadcast. One process builds its own in prepare, the same bits.
// Returns rank 0's CPU seconds spent building.
double share_resources(const Communicator& comm, RenderSetup& s, Resources& resources) {
  if (comm.size() == 1) return 0;
  const double cpu_start = process_cpu_seconds();
  std::string names;
  if (comm.rank() == 0) {
    std::ostringstream joined;
    for (const auto& n : s.engine->resource_names(s.engine_job)) joined << n << '\n';
    names = joined.str();
  }
  comm.broadcast(names);
  EngineJob builder = s.engine_job;
  builder.threads = host_cores();
  std::istringstream in(names);
  for (std::string name; std::getline(in, name);) {
    std::vector<std::uint8_t> bytes;
    if (comm.rank() == 0) try {
        bytes = s.engine->build_resource(name, builder);
      } catch (const std::exception&) {
        bytes.clear();  // the workers meet the same problem in prepare and say what it is
      }
    comm.broadcast(bytes);
    resources.items[name] = std::move(bytes);
  }
  return comm.rank() == 0 ? process_cpu_seconds() - cpu_start : 0;
}

// Every rank takes the same path through the collective steps; rank 0 then runs the master,
// the others the worker loop.
RenderOutcome render_on_ranks(RenderRequest request, const Communicator& comm) {
  RenderSetup s;
  StageReport staging;
  if (std::string why = stage_scene(request.input, request.settings, comm, staging); !why.empty())
    return failed(2, why);
  if (comm.rank() == 0 && request.verbose && staging.staged)
    std::fprintf(stderr,
                 "dispatcher: staged %d file(s), %llu bytes, to %d host(s) in %.2f s: "
                 "%llu bytes sent, %d file(s) already there\n",
                 staging.files, (unsigned long long)staging.scene_bytes, staging.hosts,
                 staging.seconds, (unsigned long long)staging.sent_bytes, staging.files_kept);
  if (auto bad = load_everywhere(request, comm, s)) return *bad;
  if (auto bad = agree_on_scene(request, comm, s)) return *bad;
  if (auto bad = partition_everywhere(request, comm, s)) return *bad;
  if (comm.rank() == 0 && request.verbose && !s.job.from_engine.empty())
    std::fprintf(stderr, "%s\n",
                 fmt::format("dispatcher: {} px tiles, prefetch {}: engine '{}' defaults ({})",
                             s.partition.tile_size, s.job.prefetch, s.job.engine,
                             s.job.from_engine.begin()->second)
                     .c_str());
  if (comm.rank() == 0 && request.verbose && s.job.bucket != BucketKind::Samples &&
      s.job.bucket_size > 0 && s.partition.tile_size != s.job.bucket_size)
    std::fprintf(stderr, "dispatcher: tiles of %d px (the engine's grid), %d asked for\n",
                 s.partition.tile_size, s.job.bucket_size);

  if (auto bad = open_on_rank0(comm, s)) return *bad;

  comm.barrier();
  const double epoch = now_seconds();
  Resources resources;
  const double resource_cpu = share_resources(comm, s, resources);
  RenderOutcome out;
  if (comm.rank() == 0) {
    out = master_on_rank0(request, comm, s, resources, epoch, resource_cpu);
  } else {
    auto port = comm.worker_port();
    out.abandon_mpi =
        run_worker(*s.engine, s.engine_job, resources, *port, comm.rank(), epoch, s.pacing);
  }
  if (out.abandon_mpi) return out;  // a dead rank cannot take part in a collective
  share_outcome(out, comm);
  return out;
}

}  // namespace

std::string rank_error(const Communicator& comm, const std::string& error) {
  std::string first;
  if (comm.max(!error.empty())) {
    const std::vector<std::string> said = comm.gather(host_name() + "\n" + error);
    for (int r = 0; r < int(said.size()) && first.empty(); ++r) {
      const auto nl = said[r].find('\n');
      const std::string host = said[r].substr(0, nl), what = said[r].substr(nl + 1);
      if (!what.empty())
        first = r == 0 ? what : fmt::format("rank {} on host {}: {}", r, host, what);
    }
    comm.broadcast(first);
  }
  return first;
}

EngineJob engine_job(const Job& job, int threads) {
  EngineJob ej;
  ej.scene = job.scene;
  ej.width = job.width, ej.height = job.height;
  ej.spp = job.spp;
  ej.seed = job.seed;
  ej.threads = threads;
  ej.options = job.engine_options;
  ej.bit_depth = job.bit_depth;
  ej.bucket_timeout = job.bucket_timeout;
  ej.memory_limit = job.engine_memory_limit;
  ej.trust_scene = job.trust_scene;
  ej.frames = job.frames;
  ej.output = job.output;
  return ej;
}

RenderOutcome render_job(const RenderRequest& request, const Communicator& comm) {
  // Measured around the whole run, after the engine (and any process it keeps) is gone.
  const double cpu_before = cpu_seconds_with_children();
  RenderOutcome out = render_on_ranks(request, comm);
  if (out.abandon_mpi) return out;
  out.cpu_seconds = comm.sum_at_root(cpu_seconds_with_children() - cpu_before);
  return out;
}

}  // namespace dispatcher
