// An engine's shared resource (Engine::shared_resource: the built-in engine's caustic photon
// map) built once on rank 0 and broadcast to the workers, which would otherwise each build
// the same thing. scripts/bench-photons measures both ways; on one host, building on every
// rank makes the ranks build the same map on the same cores. Also rank 0's messages for all
// ranks. Every broadcast here waits without spinning a core.
#pragma once

#include "adapters/engine.h"

#include <mpi.h>

namespace dispatcher {

// Rank 0: builds the resource with `job` (all of this host's cores: the workers wait for it)
// and broadcasts it. A failure sends nothing; the workers then build what they need and
// report the error themselves. Returns the bytes sent.
std::size_t broadcast_shared_resource(Engine& engine, const EngineJob& job, MPI_Comm comm);

// The other ranks: the bytes rank 0 sent (empty: nothing).
std::vector<std::uint8_t> receive_shared_resource(MPI_Comm comm);

// Rank 0's `text` on every rank (a collective call), waiting without spinning.
void broadcast_text(std::string& text, MPI_Comm comm);

}  // namespace dispatcher
