#include "dispatcher/run/render_run.h"

#include "dispatcher/run/film.h"
#include "dispatcher/run/local_link.h"
#include "dispatcher/run/master.h"
#include "dispatcher/mpi/mpi_link.h"
#include "dispatcher/run/partition.h"
#include "dispatcher/run/progress.h"
#include "dispatcher/run/scene_defaults.h"
#include "dispatcher/mpi/shared_resource.h"
#include "dispatcher/run/worker.h"

#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <thread>

namespace dispatcher {

namespace {

// Threads per rank when the job says 0: the host's cores shared among the ranks that render.
int auto_threads(MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  MPI_Comm local;
  MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &local);
  int local_size = 1;
  MPI_Comm_size(local, &local_size);
  MPI_Group world_group, local_group;
  MPI_Comm_group(comm, &world_group);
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

// Rank 0's code and message, on every rank.
void share_outcome(RenderOutcome& out, MPI_Comm comm) {
  int code = out.code;
  MPI_Bcast(&code, 1, MPI_INT, 0, comm);
  broadcast_text(out.error, comm);
  out.code = code;
}

RenderOutcome failed(int code, const std::string& why) {
  RenderOutcome out;
  out.code = code;
  out.error = why;
  return out;
}

RenderOutcome render_on_ranks(const RenderRequest& request, MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);

  // Every rank reads the same job. Rank 0 alone checks the output path.
  Job job;
  std::unique_ptr<Engine> engine;
  std::string error;
  try {
    job = load_job(request.input, request.settings);
    check_engine_installed(job.engine);
    engine = make_engine(job.engine);
    if (rank == 0)
      for (int f : job.frames) check_output(job.output_for_frame(f), "output");
  } catch (const Error& e) {
    error = e.what();
  }
  int bad = !error.empty();
  MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, comm);
  if (bad) {
    RenderOutcome out = failed(2, error.empty() ? "the job is invalid" : error);
    share_outcome(out, comm);  // rank 0's message where only rank 0 saw the problem
    return out;
  }

  EngineJob ej = engine_job(job, job.threads > 0 ? job.threads : auto_threads(comm));
  // The keys the user left alone, from the scene file (Blender's resolution, samples, frames,
  // colour management): rank 0 asks the engine, everyone gets the same job.
  if (std::string why = adopt_scene_defaults(job, ej, *engine, comm, request.verbose);
      !why.empty())
    return failed(2, why);
  Partition part;
  try {  // the same on every rank: a pure function of the job
    part = request.prefix_samples.empty()
               ? partition(job, engine->capabilities(ej))
               : prefix_partition(job, engine->capabilities(ej), request.prefix_samples);
  } catch (const Error& e) {
    return failed(2, e.what());
  }
  if (rank == 0 && request.verbose && job.bucket != BucketKind::Samples && job.bucket_size > 0 &&
      part.tile_size != job.bucket_size)
    std::fprintf(stderr, "dispatcher: tiles of %d px (the engine's grid), %d asked for\n",
                 part.tile_size, job.bucket_size);
  if (rank == 0) job.threads = ej.threads;

  MPI_Barrier(comm);
  const double epoch = now_seconds();
  RenderOutcome out;
  if (rank != 0) {
    ej.shared_resource_follows = true;
    run_mpi_worker(*engine, ej, comm, epoch);
  } else {
    double shared_cpu = 0;  // rank 0's CPU building the shared resource, part of its share
    if (size > 1) {  // with all of this host's cores: the workers wait for it
      EngineJob builder = ej;
      builder.threads = int(std::max(1u, std::thread::hardware_concurrency()));
      const double cpu_start = process_cpu_seconds();
      broadcast_shared_resource(*engine, builder, comm);
      shared_cpu = process_cpu_seconds() - cpu_start;
    }
    FrameTap tap;
    tap.prefix_samples = request.prefix_samples;
    tap.frame_done = [&](int frame, const Film& film) {
      out.channels = film.channels();
      out.encoding = film.encoding();
      if (frame == job.frames.front())
        for (int k : request.prefix_samples) out.prefixes[k] = film.prefix_pixels(k);
    };
    try {
      std::unique_ptr<Link> link;
      if (size == 1)
        link = std::make_unique<LocalLink>(*engine, ej, epoch);
      else
        link = std::make_unique<MpiLink>(comm);
      out.report = run_master(job, part, *link, size, epoch, &tap);
      out.report->master_cpu_seconds += shared_cpu;
      if (request.verbose) {
        for (auto& o : out.report->outputs) std::printf("image: %s\n", o.c_str());
        if (job.report) {
          auto files = write_report(*out.report);
          std::printf("report: %s\n", files.front().c_str());
        }
        std::fprintf(
            stderr, "%zu buckets on %d rank%s in %.2fs (master CPU %.1f%% of wall)\n",
            part.buckets.size(), size, size > 1 ? "s" : "", out.report->wall_seconds,
            100.0 * out.report->master_cpu_seconds / std::max(1e-9, out.report->wall_seconds));
      }
    } catch (const Error& e) {
      out.code = 1;
      out.error = e.what();
      out.report.reset();
    }
  }
  share_outcome(out, comm);
  return out;
}

}  // namespace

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
  ej.trust_scene = job.trust_scene;
  ej.frames = job.frames;
  ej.output = job.output;
  return ej;
}

double cpu_seconds_with_children() {
  rusage self{}, children{};
  getrusage(RUSAGE_SELF, &self);
  getrusage(RUSAGE_CHILDREN, &children);
  auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
  return seconds(self.ru_utime) + seconds(self.ru_stime) + seconds(children.ru_utime) +
         seconds(children.ru_stime);
}

RenderOutcome render_job(const RenderRequest& request, MPI_Comm comm) {
  // Measured around the whole run, after the engine (and any process it keeps) is gone.
  const double cpu_before = cpu_seconds_with_children();
  RenderOutcome out = render_on_ranks(request, comm);
  double cpu = cpu_seconds_with_children() - cpu_before, total = 0;
  MPI_Reduce(&cpu, &total, 1, MPI_DOUBLE, MPI_SUM, 0, comm);
  out.cpu_seconds = total;
  return out;
}

}  // namespace dispatcher
