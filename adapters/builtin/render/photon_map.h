// Photon-mapped caustics (Jensen): photons leave the lights toward the specular objects
// (mirrors and refractors, by solid angle x reflectance; toward the mirror images of the
// scene's objects for a mirror plane), follow their specular bounces and are stored where they
// first meet a diffuse surface after at least one; camera paths gather them there with a cone
// filter over the nearest kGatherPhotons photons (a wider disc where photons are sparse, up
// to the radius). Shooting is a fixed hash sequence of the photon index and the seed, cut into
// fixed chunks whatever the thread count, so every rank builds the same map, bit for bit.
//
// Power follows the path model's light convention (no 1/d^2): a photon that leaves a light
// of colour I in a solid angle dw and travels a path of length L carries the flux
// pi * I * L^2 * dw, which is exactly what the direct term pi * I * cos would deposit on
// the area the bundle covers if it had gone straight. A caustic's irradiance therefore
// agrees with the direct light it replaces.
#pragma once

#include "adapters/builtin/render/world.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace dispatcher::builtin {

struct Photon {
  double position[3];   // double: a caustic far from the origin keeps its shape
  float power[3];       // flux (linear colour)
  float normal[3];      // of the surface, on the side the photon arrived from
  float irradiance[3];  // estimated from the photon's neighbours when the map is built
  float reach;          // the radius of that estimate: the photon stands for no point farther
  std::uint32_t unused[2] = {};  // no padding: maps compare and travel as plain bytes
};
static_assert(sizeof(Photon) == 72);

// Photons in one density estimate: enough that a sparse region blurs instead of speckling.
constexpr std::size_t kGatherPhotons = 50;

struct PhotonSettings {
  long long count = 200000;  // photons shot (over all lights)
  double radius = 0;         // largest gather radius; 0: from the photons' spread
  int max_depth = 8;         // surface interactions per photon path
  std::uint64_t seed = 0;
  int threads = 1;
};

// True when some specular object (mirror, or transmission with ior != 1) that passes on at
// least 1/255 of its light can be lit by a light that casts shadows: only then is there a
// caustic to map that could show.
bool scene_has_caustics(const World& world);

class PhotonMap {
public:
  PhotonMap() = default;
  PhotonMap(const World& world, const PhotonSettings& settings);
  // A map received as bytes (the photons as photons() gives them).
  PhotonMap(std::vector<Photon> photons, double radius);
  // The map as plain bytes (the radius, then the photons), and back: how it travels from the
  // rank that built it to the others. from_bytes throws Error on bytes that are no map.
  std::vector<std::uint8_t> to_bytes() const;
  static PhotonMap from_bytes(const std::vector<std::uint8_t>& bytes);

  // Irradiance at p on the side n faces: the estimate of the nearest photon that arrived on
  // that side, if p lies within the disc that estimate covered (0 outside every caustic).
  Color irradiance(Vec3 p, Vec3 n) const;
  // The density estimate itself: the k nearest photons within radius() that arrived on n's
  // side, cone filtered. `reach` receives the radius of the disc used. The search starts at
  // the radius `start` (0: radius() / 64) and doubles until it holds k photons; the estimate
  // is the same from any start, a good guess (a neighbour's reach) only makes it cheaper.
  Color estimate(Vec3 p, Vec3 n, std::size_t k = kGatherPhotons, double* reach = nullptr,
                 double start = 0) const;

  // The most memory a map of n photons (shot, or received) takes while it is built: the
  // photons twice (gathered in parts, or received as bytes, then the map's own), the search
  // tree (its copy of positions and normals, its nodes, the order it sorts) and the
  // estimates' scratch. What the engine's memory limit counts for the map.
  static constexpr std::uint64_t bytes_for(std::uint64_t n) {
    constexpr std::uint64_t tree = 3 * sizeof(double) + 3 * sizeof(float) +
                                   2 * sizeof(std::uint32_t) + 16;  // a node per photon, at most
    constexpr std::uint64_t estimates = 3 * sizeof(double) + sizeof(double);
    return n * (2 * sizeof(Photon) + tree + estimates);
  }

  double radius() const { return radius_; }
  std::size_t size() const { return photons_.size(); }
  const std::vector<Photon>& photons() const { return photons_; }

private:
  // Calls f(i, squared distance) for each photon nearer to p than sqrt(r2), i its place in
  // leaves_ (leaf order); f may shrink r2. Near sides of splits first.
  template <class F>
  void search(Vec3 p, double& r2, F&& f) const;
  bool faces(std::size_t i, Vec3 n) const {  // leaves_ photon i arrived on n's side
    return leaves_.nx[i] * n.x + leaves_.ny[i] * n.y + leaves_.nz[i] * n.z > 0;
  }
  void estimate_at_photons(int threads);
  void index_photons();  // builds the search tree over photons_' positions
  std::uint32_t build_tree(std::vector<std::uint32_t>& order, std::size_t lo, std::size_t hi);
  void find_reach();  // reach_ from the photons' estimates

  // A kd-tree over the photons with up to kLeafPhotons in a leaf, so that a search scans a
  // few neighbouring photons where a tree of single photons would branch at every one. An
  // interior node's first child follows it.
  static constexpr std::size_t kLeafPhotons = 8;
  struct Node {
    double split = 0;         // interior: photons of the first child lie at or below it
    std::uint32_t index = 0;  // interior: the second child; leaf: its first in leaves_
    std::uint8_t axis = 0;    // interior: the axis split
    std::uint8_t count = 0;   // 0: interior; otherwise a leaf of that many photons
  };
  // The photons in the tree's leaf order, one array per coordinate.
  struct LeafPhotons {
    std::vector<double> x, y, z;        // position
    std::vector<float> nx, ny, nz;      // normal
    std::vector<std::uint32_t> photon;  // its index in photons_
  };

  std::vector<Photon> photons_;  // in the order they were shot
  double radius_ = 0;
  std::vector<Node> nodes_;
  LeafPhotons leaves_;
  double reach_ = 0;  // the widest disc any photon's estimate covers (and at most radius_)
};

}  // namespace dispatcher::builtin
