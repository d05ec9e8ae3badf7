// Building the caustic photon map on every rank against building it once on the master and
// broadcasting its bytes (MPI_Bcast), the two ways the map can be the same on every rank.
// Run under mpirun by scripts/bench-photons; rank 0 plays the dispatcher's master, which
// renders nothing, so in the per-rank way only ranks 1.. build. Prints the times of every
// round, the medians and their ratio, and checks that both ways give identical bytes.
// THREADS is the threads of each build: a master that builds alone may use the cores the
// workers would have used (give it their sum to compare that).
//   mpirun -np 3 bench_photon_map SCENE PHOTONS THREADS ROUNDS [MASTER_THREADS]
#include "adapters/builtin/render/photon_map.h"
#include "adapters/builtin/render/world.h"
#include "adapters/builtin/sdl/parser.h"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <vector>

using namespace dispatcher::builtin;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Waits without spinning (a blocking MPI call spins a full core, which on a machine with
// fewer cores than ranks would slow the ranks that work), as the dispatcher waits.
void wait(MPI_Request& request) {
  for (int done = 0; MPI_Test(&request, &done, MPI_STATUS_IGNORE), !done;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void barrier() {
  MPI_Request r;
  MPI_Ibarrier(MPI_COMM_WORLD, &r);
  wait(r);
}

void broadcast_from_master(void* data, int count, MPI_Datatype type) {
  MPI_Request r;
  MPI_Ibcast(data, count, type, 0, MPI_COMM_WORLD, &r);
  wait(r);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  if (argc != 5 && argc != 6) {
    if (rank == 0) {
      std::fprintf(stderr,
                   "usage: bench_photon_map SCENE PHOTONS THREADS ROUNDS [MASTER_THREADS]\n");
    }
    MPI_Finalize();
    return 2;
  }
  Parser parser;
  parser.set_image_size(320, 240);
  const World world(parser.parse_file(argv[1]), 320, 240);
  PhotonSettings settings;
  settings.count = std::atoll(argv[2]);
  settings.threads = std::atoi(argv[3]);
  const int rounds = std::atoi(argv[4]);
  PhotonSettings master_settings = settings;
  master_settings.threads = argc == 6 ? std::atoi(argv[5]) : settings.threads;

  std::vector<double> per_rank, broadcast, build_only, bcast_only;
  bool identical = true;
  std::size_t bytes = 0, stored = 0;
  for (int round = 0; round < rounds; ++round) {
    // Every worker builds its own.
    barrier();
    double t0 = now();
    PhotonMap own;
    if (rank != 0 || ranks == 1) own = PhotonMap(world, settings);
    barrier();
    per_rank.push_back(now() - t0);

    // The master builds, everyone receives.
    barrier();
    t0 = now();
    PhotonMap master;
    std::vector<Photon> tree;
    double radius = 0;
    unsigned long long count = 0;
    if (rank == 0) {
      master = PhotonMap(world, master_settings);
      tree = master.photons();
      radius = master.radius();
      count = tree.size();
    }
    const double built = now() - t0;
    broadcast_from_master(&count, 1, MPI_UNSIGNED_LONG_LONG);
    broadcast_from_master(&radius, 1, MPI_DOUBLE);
    tree.resize(count);
    broadcast_from_master(tree.data(), static_cast<int>(count * sizeof(Photon)), MPI_BYTE);
    const PhotonMap received = rank == 0 ? master : PhotonMap(std::move(tree), radius);
    barrier();
    broadcast.push_back(now() - t0);
    build_only.push_back(built);
    bcast_only.push_back(broadcast.back() - built);
    bytes = count * sizeof(Photon);
    stored = count;
    if (rank != 0) {
      identical = identical && own.photons().size() == received.photons().size() &&
                  std::memcmp(own.photons().data(), received.photons().data(), bytes) == 0;
    }
  }
  int same = identical ? 1 : 0, all_same = 0;
  MPI_Reduce(&same, &all_same, 1, MPI_INT, MPI_MIN, 0, MPI_COMM_WORLD);
  if (rank == 0) {
    std::printf(
        "%d ranks, %lld photons shot, %zu stored (%.1f MB), %d thread(s) per worker's "
        "build, %d for the master's\n",
        ranks, settings.count, stored, bytes / 1e6, settings.threads, master_settings.threads);
    for (int r = 0; r < rounds; ++r) {
      std::printf("round %d: per-rank build %.3fs | master build %.3fs + broadcast %.3fs = %.3fs\n",
                  r + 1, per_rank[r], build_only[r], bcast_only[r], broadcast[r]);
    }
    std::printf("median: per-rank %.3fs, master + broadcast %.3fs (build %.3fs, broadcast %.3fs)\n",
                median(per_rank), median(broadcast), median(build_only), median(bcast_only));
    std::printf("ratio per-rank / broadcast: %.3f\n", median(per_rank) / median(broadcast));
    std::printf("maps: %s\n", all_same ? "identical on every rank both ways" : "DIFFERENT");
  }
  MPI_Finalize();
  return 0;
}
