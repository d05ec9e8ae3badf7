// Rank 0's side in the OpenImageIO module (rank_zero.h).
#include "dispatcher/compare/compare.h"
#include "dispatcher/run/display.h"
#include "dispatcher/run/live_server.h"
#include "dispatcher/run/rank_zero.h"
#include "dispatcher/simulate/simulate.h"

#include <cstdio>

namespace dispatcher {

namespace {

// The live page and its server, which serves it from threads of its own.
struct LiveSession {
  LiveView view;
  LiveServer server;
  LiveSession(const Job& job, const Partition& partition, int ranks)
      : view(job, partition, ranks), server(view, job.serve_host, job.serve_port) {}
};

class Side final : public OiioSide {
public:
  std::shared_ptr<LiveView> serve(const Job& job, const Partition& partition,
                                  int ranks) const override {
    auto session = std::make_shared<LiveSession>(job, partition, ranks);
    std::fprintf(stderr, "dispatcher: watch the render at %s\n", session->server.url().c_str());
    return std::shared_ptr<LiveView>(session, &session->view);
  }

  void check_display(const DisplayTransform& t) const override { check_display_transform(t); }

  int compare(const CompareOptions& options, const Communicator& comm) const override {
    return run_compare(options, comm);
  }
  int simulate(const SimulateOptions& options) const override { return run_simulate(options); }
  int advise(const AdviseOptions& options) const override { return run_advise(options); }
};

}  // namespace

}  // namespace dispatcher

extern "C" const dispatcher::OiioSide* dispatcher_oiio_side() {
  static const dispatcher::Side side;
  return &side;
}
