#include "dispatcher/run/rank_zero.h"

#include "dispatcher/core/files.h"
#include "dispatcher/core/oiio_module.h"
#include "dispatcher/run/film.h"
#include "dispatcher/run/local_link.h"
#include "dispatcher/run/master.h"
#include "dispatcher/run/report.h"

#include <algorithm>
#include <cstdio>

namespace dispatcher {

RenderOutcome master_on_rank0(const RenderRequest& request, const Communicator& comm,
                              RenderSetup& s, const Resources& resources, double epoch,
                              double resource_cpu) {
  RenderOutcome out;
  bool resuming = false;  // the journal holds an earlier run's buckets: it stays
  FrameTap tap;
  tap.prefix_samples = request.prefix_samples;
  tap.frame_done = [&](int frame, const Film& film) {
    out.channels = film.channels();
    out.encoding = film.encoding();
    if (frame == s.job.frames.front())
      for (int k : request.prefix_samples) out.prefixes[k] = film.prefix_pixels(k);
  };
  try {
    std::unique_ptr<Link> link;
    if (comm.size() == 1)
      link = std::make_unique<LocalLink>(*s.engine, s.engine_job, resources, epoch, s.pacing);
    else
      link = comm.master_link();
    const SteadyClock clock;
    MasterOptions options;
    options.mpi_ranks = comm.size();
    options.epoch = epoch;
    options.journal = s.journal.get();
    resuming = !s.resumed.empty() || !s.frames_done.empty();
    options.resumed = std::move(s.resumed);
    options.frames_done = s.frames_done;
    options.peers_lost = &out.abandon_mpi;
    options.live = s.live.get();
    out.report = run_master(s.job, s.partition, *link, clock, options, &tap);
    out.report->master_cpu_seconds += resource_cpu;
    if (request.verbose) {
      for (auto& o : out.report->outputs) std::printf("image: %s\n", display_path(o).c_str());
      if (s.job.report) {
        const auto files = write_report(*out.report);  // the JSON first, the page last
        std::printf("report: %s\n", display_path(files.front()).c_str());
        std::printf("page: %s\n", display_path(files.back()).c_str());
      }
      std::fprintf(
          stderr, "%zu buckets on %d rank%s in %.2fs (master CPU %.1f%% of wall)\n",
          s.partition.buckets.size(), comm.size(), comm.size() > 1 ? "s" : "",
          out.report->wall_seconds,
          100.0 * out.report->master_cpu_seconds / std::max(1e-9, out.report->wall_seconds));
    }
  } catch (const std::exception& e) {
    out.code = 1;
    out.error = e.what();
    out.report.reset();
    // A run that failed before finishing any bucket leaves no journal: nothing to resume.
    if (s.journal && s.journal->appended() == 0 && !resuming) s.journal->remove();
  }
  return out;
}

bool job_needs_oiio(const Job& job, int channels) {
  return job.serve_port >= 0 || job.display ||
         !writes_without_oiio(job.output, channels, Encoding::Linear, nullptr);
}

const OiioSide& oiio_side() {
  using Entry = const OiioSide* (*)();
  static const OiioSide* side =
      reinterpret_cast<Entry>(oiio_module_entry("dispatcher_oiio_side"))();
  return *side;
}

}  // namespace dispatcher
