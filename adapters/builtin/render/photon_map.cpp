#include "adapters/builtin/render/photon_map.h"

#include "adapters/builtin/render/sampling.h"
#include "adapters/builtin/render/scattering.h"
#include "adapters/engine.h"
#include "dispatcher/core/parallel.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

namespace dispatcher::builtin {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::uint64_t kPhotonSeed = 0x70686f746f6e73ULL;  // keeps photons apart from pixels
constexpr long long kChunk = 4096;  // photons per unit of work: fixed, so threads do not matter
constexpr std::size_t kMaxCasters = 64;

// A specular surface reflecting or refracting less than this fraction of its light cannot add
// a caustic that shows in an 8-bit image (its light is under one level of the direct light's).
constexpr double kVisibleStrength = 1.0 / 255;

// Where photons are aimed: a bounding sphere of something that can cast a caustic, or of the
// mirror image of an object in a mirror plane (photons toward it reach the object after one
// reflection); unbounded ones are seen from every light in every direction. `strength`: the
// fraction of light the surface sends on (photons are shared by solid angle x strength).
struct Caster {
  Vec3 centre;
  double radius = 0;
  bool unbounded = false;
  double strength = 1;
};

// How much of the light a primitive reflects or refracts (0: none; a refractor counts 1). A
// rough (GGX) surface makes no caustic: camera paths reach the lights through its lobes.
double specular_strength(const World& world, const Primitive& p) {
  if (p.type == ShapeType::Csg) {
    double s = 0;
    for (const Primitive& c : world.geometry().csg[p.extra].children)
      s = std::max(s, specular_strength(world, c));
    return s;
  }
  const TextureRecord& t = world.texture(p);
  if (microfacet_alpha(t.finish) > 0) return 0;
  if (!t.opaque && world.interior(p).ior != 1) return 1;
  return t.finish.reflection.max();
}

Caster sphere_round(const Bounds& b, double strength) {
  return {b.centroid(), 0.5 * length(b.hi - b.lo), false, strength};
}

// Spheres round `boxes`, or one round all of them when there are too many (a glass mesh).
std::vector<Caster> spheres_round(const std::vector<Bounds>& boxes,
                                  const std::vector<double>& strength) {
  std::vector<Caster> out;
  if (boxes.size() > kMaxCasters) {
    Bounds all;
    double s = 0;
    for (std::size_t i = 0; i < boxes.size(); ++i)
      all.extend(boxes[i]), s = std::max(s, strength[i]);
    return {sphere_round(all, s)};
  }
  for (std::size_t i = 0; i < boxes.size(); ++i) out.push_back(sphere_round(boxes[i], strength[i]));
  return out;
}

std::vector<Caster> find_casters(const World& world) {
  std::vector<Bounds> specular, everything;
  std::vector<double> strength;
  for (const Primitive& p : world.bounded_primitives()) {
    const Bounds b = primitive_bounds(p, world.geometry());
    everything.push_back(b);
    const double s = specular_strength(world, p);
    if (s < kVisibleStrength) continue;
    specular.push_back(b);
    strength.push_back(s);
  }
  std::vector<Caster> casters = spheres_round(specular, strength);
  // An opaque mirror plane lights the bounded objects (nothing else is there to light, when it
  // is the only unbounded object) along the lines toward their mirror images in it: photons
  // aim at those images (Jensen's projection map for a plane), not at the whole sky.
  const auto& unbounded = world.unbounded_primitives();
  for (const Primitive& p : unbounded) {
    const double s = specular_strength(world, p);
    if (s < kVisibleStrength) continue;
    const bool mirror_plane = p.type == ShapeType::Plane && p.transform < 0 &&
                              world.texture(p).opaque && unbounded.size() == 1;
    if (!mirror_plane) {
      casters.push_back({Vec3(0), 0, true, s});
      continue;
    }
    for (Caster image : spheres_round(everything, std::vector<double>(everything.size(), s))) {
      image.centre = image.centre - p.a * (2 * (dot(p.a, image.centre) - p.radius));
      casters.push_back(image);
    }
  }
  return casters;
}

// Can light from `light` reach the caster at all (spotlight cones)?
bool lights(const Light& light, const Caster& c) {
  if (light.shadowless) return false;  // its light passes every object already
  if (!light.spotlight || c.unbounded) return true;
  const Vec3 to = c.centre - light.position;
  const double d = length(to);
  if (d <= c.radius) return true;
  const double centre_angle = std::acos(std::clamp(dot(to / d, light.direction), -1.0, 1.0));
  const double half_width = std::asin(std::min(1.0, c.radius / d));
  const double edge = light.cos_radius > 0 ? std::acos(std::max(0.0, light.cos_falloff)) : kPi / 2;
  return centre_angle - half_width < edge;
}

// The cone of directions from `from` toward a caster: cos of its half angle (-1: all).
double cone_cos(const Caster& c, Vec3 from) {
  if (c.unbounded) return -1;
  const double d = length(c.centre - from);
  if (d <= c.radius) return -1;
  const double s = c.radius / d;
  return std::sqrt(std::max(0.0, 1 - s * s));
}

struct Shooter {
  const World& world;
  const PhotonSettings& settings;
  std::vector<Caster> casters;
  std::vector<std::size_t> light_of;    // photon-emitting lights, by index into lights()
  std::vector<long long> first_photon;  // per emitting light; with a final total

  void shoot(long long index, std::vector<Photon>& out) const;
};

void Shooter::shoot(long long index, std::vector<Photon>& out) const {
  const std::size_t k =
      std::upper_bound(first_photon.begin(), first_photon.end(), index) - first_photon.begin() - 1;
  const Light& light = world.lights()[light_of[k]];
  const long long n_light = first_photon[k + 1] - first_photon[k];
  const WhiteNoise rng(static_cast<std::uint32_t>(index), static_cast<std::uint32_t>(index >> 32),
                       0, settings.seed ^ kPhotonSeed);
  const Vec3 origin = light.point(rng.get(0), rng.get(1));

  // Directions: choose a caster's cone by its solid angle times its strength, then uniformly
  // inside it. Cones may overlap, so the density of a direction counts every cone that holds
  // it (each by its strength).
  std::vector<double> cos_max(casters.size());
  double total = 0;
  for (std::size_t c = 0; c < casters.size(); ++c) {
    cos_max[c] = lights(light, casters[c]) ? cone_cos(casters[c], origin) : 1;
    total += 2 * kPi * (1 - cos_max[c]) * casters[c].strength;
  }
  if (total <= 0) return;
  double pick = rng.get(2) * total;
  std::size_t chosen = 0;
  for (; chosen + 1 < casters.size(); ++chosen) {
    pick -= 2 * kPi * (1 - cos_max[chosen]) * casters[chosen].strength;
    if (pick < 0) break;
  }
  const Vec3 axis = casters[chosen].unbounded || cos_max[chosen] == -1
                        ? Vec3(0, 1, 0)
                        : normalize(casters[chosen].centre - origin);
  const double cos_t = 1 - rng.get(3) * (1 - cos_max[chosen]);
  const double sin_t = std::sqrt(std::max(0.0, 1 - cos_t * cos_t));
  const double phi = 2 * kPi * rng.get(4);
  Vec3 s, t;
  orthonormal_basis(axis, s, t);
  const Vec3 dir =
      normalize(s * (sin_t * std::cos(phi)) + t * (sin_t * std::sin(phi)) + axis * cos_t);
  double covering = 0;
  for (std::size_t c = 0; c < casters.size(); ++c) {
    if (cos_max[c] < 1 &&
        (cos_max[c] == -1 || dot(dir, normalize(casters[c].centre - origin)) >= cos_max[c])) {
      covering += casters[c].strength;
    }
  }
  if (covering == 0) covering = casters[chosen].strength;  // on its own cone's rim, by rounding
  const double pdf = covering / total;
  const Color base = light.color * (kPi / (static_cast<double>(n_light) * pdf));

  Ray ray{origin, dir};
  Color throughput(1);
  double travelled = 0;
  int specular = 0;
  for (int depth = 0; depth < settings.max_depth; ++depth) {
    Hit hit;
    if (!world.intersect(ray, 0, kInfinity, hit)) return;
    travelled += hit.t;
    const Material m = world.material_at(*hit.primitive, hit.point);
    const bool outside = dot(ray.d, hit.normal) < 0;
    const Vec3 n = outside ? hit.normal : -hit.normal;
    if (specular > 0 && !m.diffuse.is_black()) {
      const double att = light.attenuation(-dir, travelled);
      const Color power = base * throughput * (att * travelled * travelled);
      if (power.max() > 0 && power.is_finite()) {
        Photon p;
        p.position[0] = hit.point.x;
        p.position[1] = hit.point.y;
        p.position[2] = hit.point.z;
        p.power[0] = static_cast<float>(power.r);
        p.power[1] = static_cast<float>(power.g);
        p.power[2] = static_cast<float>(power.b);
        p.normal[0] = static_cast<float>(n.x);
        p.normal[1] = static_cast<float>(n.y);
        p.normal[2] = static_cast<float>(n.z);
        p.irradiance[0] = p.irradiance[1] = p.irradiance[2] = 0;
        p.reach = 0;
        out.push_back(p);
      }
    }
    const std::uint32_t dim = 5 + 3 * static_cast<std::uint32_t>(depth);
    switch (choose_lobe(m, rng.get(dim))) {
      case Lobe::Diffuse:
      case Lobe::None:
        return;  // diffuse light is the camera paths' business
      case Lobe::Mirror:
        if (m.alpha > 0) return;  // a rough surface ends photons (see specular_strength)
        throughput *= m.mirror / m.p_mirror;
        ray = spawn_ray(hit, n, reflect(ray.d, n));
        ++specular;
        break;
      case Lobe::Transmission: {
        throughput *= m.transmission / m.p_transmission;
        if (m.ior == 1) {  // straight through, tinted: shadow rays carry that light already
          ray = spawn_ray(hit, ray.d, ray.d);
          break;
        }
        if (m.alpha > 0) return;
        const Refraction r = refract_dielectric(ray.d, n, outside ? 1 / m.ior : m.ior);
        const Vec3 next = rng.get(dim + 1) < r.reflectance ? reflect(ray.d, n) : r.refracted;
        ray = spawn_ray(hit, next, next);
        ++specular;
        break;
      }
    }
    const double q = std::max(0.0, 1 - throughput.max());
    if (depth >= 2 && q > 0) {
      if (rng.get(dim + 2) < q) return;
      throughput = throughput / (1 - q);
    }
  }
}

// The largest gather radius, from the photons' spread: 1/50 of the diagonal of the box that
// holds the middle 98 % of them along each axis (a few photons fly far along a plane).
double auto_radius(const std::vector<Photon>& photons) {
  if (photons.empty()) return 1;
  Vec3 extent;
  double scale = 0;
  std::vector<double> v(photons.size());
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < photons.size(); ++i) v[i] = photons[i].position[a];
    const std::size_t lo = v.size() / 100, hi = v.size() - 1 - v.size() / 100;
    std::nth_element(v.begin(), v.begin() + lo, v.end());
    const double vlo = v[lo];
    std::nth_element(v.begin(), v.begin() + hi, v.end());
    extent[a] = std::max(0.0, v[hi] - vlo);
    scale = std::max({scale, std::abs(v[hi]), std::abs(vlo)});
  }
  // Never below what the positions can resolve, whatever the scene's size.
  return std::max(length(extent) / 50, 1e-12 * scale + 1e-300);
}

}  // namespace

bool scene_has_caustics(const World& world) {
  const std::vector<Caster> casters = find_casters(world);
  for (const Light& l : world.lights()) {
    for (const Caster& c : casters) {
      if (lights(l, c)) return true;
    }
  }
  return false;
}

PhotonMap::PhotonMap(const World& world, const PhotonSettings& settings) {
  Shooter shooter{world, settings, find_casters(world), {}, {}};
  // Photons per light in proportion to its brightness, among the lights that reach a caster.
  std::vector<double> weight;
  double total = 0;
  for (std::size_t i = 0; i < world.lights().size(); ++i) {
    const Light& l = world.lights()[i];
    bool reaches = false;
    for (const Caster& c : shooter.casters) reaches = reaches || lights(l, c);
    if (!reaches || !(l.color.average() > 0)) continue;
    shooter.light_of.push_back(i);
    weight.push_back(l.color.average());
    total += l.color.average();
  }
  long long given = 0;
  for (std::size_t k = 0; k < weight.size(); ++k) {
    shooter.first_photon.push_back(given);
    given = k + 1 == weight.size()
                ? settings.count
                : given + static_cast<long long>(settings.count * (weight[k] / total));
  }
  shooter.first_photon.push_back(given);
  if (weight.empty() || settings.count <= 0) {
    radius_ = settings.radius > 0 ? settings.radius : 1;
    return;
  }
  // Fixed chunks, taken by any thread, joined in chunk order.
  const long long chunks = (settings.count + kChunk - 1) / kChunk;
  std::vector<std::vector<Photon>> parts(static_cast<std::size_t>(chunks));
  const int threads = std::clamp<long long>(settings.threads, 1, chunks);
  parallel_for(chunks, threads, [&](long long c, int) {
    std::vector<Photon>& out = parts[static_cast<std::size_t>(c)];
    for (long long i = c * kChunk; i < std::min(settings.count, (c + 1) * kChunk); ++i) {
      shooter.shoot(i, out);
    }
  });
  std::size_t stored = 0;
  for (const auto& part : parts) stored += part.size();
  photons_.reserve(stored);
  for (const auto& part : parts) photons_.insert(photons_.end(), part.begin(), part.end());
  std::vector<std::vector<Photon>>().swap(parts);  // one copy from here on
  radius_ = settings.radius > 0 ? settings.radius : auto_radius(photons_);
  index_photons();
  estimate_at_photons(threads);
  find_reach();
}

PhotonMap::PhotonMap(std::vector<Photon> photons, double radius)
    : photons_(std::move(photons)), radius_(radius) {
  index_photons();
  find_reach();
}

void PhotonMap::index_photons() {
  std::vector<std::uint32_t> order;
  for (std::size_t i = 0; i < photons_.size(); ++i) {
    // A photon somewhere no distance can be measured from stands for no point.
    const Photon& ph = photons_[i];
    if (std::isfinite(ph.position[0]) && std::isfinite(ph.position[1]) &&
        std::isfinite(ph.position[2]))
      order.push_back(static_cast<std::uint32_t>(i));
  }
  nodes_.clear();
  leaves_ = {};
  if (!order.empty()) build_tree(order, 0, order.size());
  for (auto* v : {&leaves_.x, &leaves_.y, &leaves_.z}) v->reserve(order.size());
  for (auto* v : {&leaves_.nx, &leaves_.ny, &leaves_.nz}) v->reserve(order.size());
  leaves_.photon.reserve(order.size());
  for (const std::uint32_t i : order) {
    const Photon& ph = photons_[i];
    leaves_.x.push_back(ph.position[0]);
    leaves_.y.push_back(ph.position[1]);
    leaves_.z.push_back(ph.position[2]);
    leaves_.nx.push_back(ph.normal[0]);
    leaves_.ny.push_back(ph.normal[1]);
    leaves_.nz.push_back(ph.normal[2]);
    leaves_.photon.push_back(i);
  }
}

void PhotonMap::find_reach() {
  reach_ = 0;
  for (const Photon& ph : photons_) {
    if (std::isfinite(ph.reach)) reach_ = std::max(reach_, static_cast<double>(ph.reach));
  }
  reach_ = std::min(reach_, radius_);
}

std::uint32_t PhotonMap::build_tree(std::vector<std::uint32_t>& order, std::size_t lo,
                                    std::size_t hi) {
  const auto at = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  if (hi - lo <= kLeafPhotons) {
    nodes_[at].index = static_cast<std::uint32_t>(lo);
    nodes_[at].count = static_cast<std::uint8_t>(hi - lo);
    return at;
  }
  // At the median of the widest axis, with every photon at the median's coordinate on its
  // second side: photons on a plane (a floor: every y the same) then stay together, on the
  // side where a lookup in that plane looks first. An axis where those ties leave the first
  // side under a third of the photons is passed over for the next widest (the tree's depth
  // stays within log base 3/2 of the photons); where every axis is so, the plain median.
  double mn[3], mx[3];
  for (int a = 0; a < 3; ++a) mn[a] = mx[a] = photons_[order[lo]].position[a];
  for (std::size_t i = lo; i < hi; ++i) {
    for (int a = 0; a < 3; ++a) {
      mn[a] = std::min(mn[a], photons_[order[i]].position[a]);
      mx[a] = std::max(mx[a], photons_[order[i]].position[a]);
    }
  }
  int axes[3] = {0, 1, 2};
  std::stable_sort(axes, axes + 3, [&](int x, int y) { return mx[x] - mn[x] > mx[y] - mn[y]; });
  const auto first = order.begin() + static_cast<std::ptrdiff_t>(lo);
  const auto half = order.begin() + static_cast<std::ptrdiff_t>(lo + (hi - lo) / 2);
  auto median = [&](int a) {  // the median photon's coordinate a, [lo, half) at or below it
    std::nth_element(first, half, order.begin() + static_cast<std::ptrdiff_t>(hi),
                     [a, this](std::uint32_t x, std::uint32_t y) {
                       return photons_[x].position[a] < photons_[y].position[a];
                     });
    return photons_[*half].position[a];
  };
  int axis = -1;
  double split = 0;
  std::size_t mid = 0;
  for (const int a : axes) {
    const double v = median(a);
    const auto ties =
        std::partition(first, half, [&](std::uint32_t x) { return photons_[x].position[a] < v; });
    if (3 * static_cast<std::size_t>(ties - first) >= hi - lo) {
      axis = a;
      split = v;
      mid = static_cast<std::size_t>(ties - order.begin());
      break;
    }
  }
  if (axis < 0) {  // no axis separates: the plain median, ties on both sides
    axis = axes[0];
    split = median(axis);
    mid = static_cast<std::size_t>(half - order.begin());
  }
  build_tree(order, lo, mid);
  const std::uint32_t second = build_tree(order, mid, hi);
  nodes_[at].split = split;
  nodes_[at].index = second;
  nodes_[at].axis = static_cast<std::uint8_t>(axis);
  return at;
}

std::vector<std::uint8_t> PhotonMap::to_bytes() const {
  std::vector<std::uint8_t> bytes(sizeof radius_ + photons_.size() * sizeof(Photon));
  std::memcpy(bytes.data(), &radius_, sizeof radius_);
  if (!photons_.empty()) {
    std::memcpy(bytes.data() + sizeof radius_, photons_.data(), photons_.size() * sizeof(Photon));
  }
  return bytes;
}

PhotonMap PhotonMap::from_bytes(const std::vector<std::uint8_t>& bytes) {
  double radius = 0;
  if (bytes.size() < sizeof radius || (bytes.size() - sizeof radius) % sizeof(Photon) != 0) {
    throw Error(fmt::format(
        "builtin: a shared photon map of {} bytes is not a whole number of photons", bytes.size()));
  }
  std::memcpy(&radius, bytes.data(), sizeof radius);
  std::vector<Photon> photons((bytes.size() - sizeof radius) / sizeof(Photon));
  if (!photons.empty())
    std::memcpy(photons.data(), bytes.data() + sizeof radius, bytes.size() - sizeof radius);
  if (!(radius > 0) || !std::isfinite(radius)) {
    throw Error(fmt::format("builtin: a shared photon map has the gather radius {}", radius));
  }
  return PhotonMap(std::move(photons), radius);
}

template <class F>
void PhotonMap::search(Vec3 p, double& r2, F&& f) const {
  if (nodes_.empty()) return;
  const double q[3] = {p.x, p.y, p.z};
  struct Far {
    std::uint32_t node;
    double d2;  // squared distance from p to the split plane
  };
  Far stack[64];  // one per level: the tree is at most ~50 deep (build_tree)
  int top = 0;
  std::uint32_t at = 0;
  for (;;) {
    while (nodes_[at].count == 0) {
      const Node& nd = nodes_[at];
      const double delta = q[nd.axis] - nd.split;
      if (delta < 0) {
        stack[top++] = {nd.index, delta * delta};
        at = at + 1;
      } else {
        stack[top++] = {at + 1, delta * delta};
        at = nd.index;
      }
    }
    const Node& leaf = nodes_[at];
    for (std::size_t i = leaf.index; i < leaf.index + leaf.count; ++i) {
      const double dx = leaves_.x[i] - p.x, dy = leaves_.y[i] - p.y, dz = leaves_.z[i] - p.z;
      const double d2 = dx * dx + dy * dy + dz * dz;
      if (d2 < r2) f(i, d2);
    }
    do {
      if (top == 0) return;
      --top;
    } while (!(stack[top].d2 < r2));
    at = stack[top].node;
  }
}

Color PhotonMap::irradiance(Vec3 p, Vec3 n) const {
  // The nearest photon that arrived on n's side, searched no wider than the widest estimate's
  // disc (a photon farther than that stands for no point here).
  double r2 = reach_ * reach_;
  std::size_t nearest = leaves_.photon.size();
  search(p, r2, [&](std::size_t i, double d2) {
    if (!faces(i, n)) return;
    r2 = d2;
    nearest = i;
  });
  if (nearest == leaves_.photon.size()) return Color(0);
  const Photon& ph = photons_[leaves_.photon[nearest]];
  if (r2 >= static_cast<double>(ph.reach) * ph.reach) return Color(0);
  return {ph.irradiance[0], ph.irradiance[1], ph.irradiance[2]};
}

void PhotonMap::estimate_at_photons(int threads) {
  // In the tree's leaf order, neighbours one after the other, so that each estimate's search
  // can start from the disc of the one before. A photon with no position keeps no estimate.
  std::vector<Color> e(photons_.size());
  std::vector<double> reach(photons_.size());
  const std::size_t chunk = static_cast<std::size_t>(kChunk), n = leaves_.photon.size();
  const auto chunks = static_cast<long long>((n + chunk - 1) / chunk);
  parallel_for(chunks, threads, [&](long long c, int) {
    const std::size_t begin = static_cast<std::size_t>(c) * chunk;
    double start = 0;
    for (std::size_t i = begin; i < std::min(n, begin + chunk); ++i) {
      const std::size_t k = leaves_.photon[i];
      const Photon& ph = photons_[k];
      e[k] = estimate(Vec3(ph.position[0], ph.position[1], ph.position[2]),
                      Vec3(ph.normal[0], ph.normal[1], ph.normal[2]), kGatherPhotons, &reach[k],
                      1.25 * start);  // a little wider: one search mostly does
      start = reach[k];
    }
  });
  for (std::size_t i = 0; i < photons_.size(); ++i) {
    photons_[i].irradiance[0] = static_cast<float>(e[i].r);
    photons_[i].irradiance[1] = static_cast<float>(e[i].g);
    photons_[i].irradiance[2] = static_cast<float>(e[i].b);
    photons_[i].reach = static_cast<float>(reach[i]);
  }
}

Color PhotonMap::estimate(Vec3 p, Vec3 n, std::size_t k, double* reach, double start) const {
  if (reach) *reach = 0;
  if (photons_.empty() || k == 0) return Color(0);
  // The nearest photons in a max-heap on distance; once it is full, the search shrinks to it.
  struct Near {
    double d2;
    const Photon* photon;
    bool operator<(const Near& o) const { return d2 < o.d2; }
  };
  std::vector<Near> heap(k);
  std::size_t count = 0;
  double r2 = 0;
  // A wide first search would look at far too many photons before the heap is full: start
  // small and widen until k are found or the radius is reached. The k nearest are the same.
  for (double trial = start > 0 ? std::min(start, radius_) : radius_ / 64;;
       trial = std::min(2 * trial, radius_)) {
    count = 0;
    r2 = trial * trial;
    search(p, r2, [&](std::size_t i, double d2) {
      if (!faces(i, n)) return;  // arrived on the other side
      const Photon& ph = photons_[leaves_.photon[i]];
      if (count < k) {
        heap[count++] = {d2, &ph};
        std::push_heap(heap.begin(), heap.begin() + count);
      } else {
        std::pop_heap(heap.begin(), heap.end());
        heap[k - 1] = {d2, &ph};
        std::push_heap(heap.begin(), heap.end());
      }
      if (count == k) r2 = heap[0].d2;
    });
    if (count == k || trial >= radius_) break;
  }
  if (count == 0 || !(r2 > 0)) return Color(0);
  const double r = std::sqrt(r2);
  if (reach) *reach = r;
  Color sum(0);
  // In a fixed order (nearest first), so that the sum does not depend on the search.
  std::sort_heap(heap.begin(), heap.begin() + count);
  for (std::size_t i = 0; i < count; ++i) {
    const Photon& ph = *heap[i].photon;
    const double w = 1 - std::sqrt(heap[i].d2) / r;  // cone filter (Jensen, k = 1)
    sum += Color(ph.power[0], ph.power[1], ph.power[2]) * w;
  }
  // The cone filter's integral over the disc is pi r^2 / 3.
  return sum * (3 / (kPi * r2));
}

}  // namespace dispatcher::builtin
