#include "adapters/builtin/world.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "adapters/engine.h"

namespace dispatcher::builtin {

namespace {

Color clamp01(Color c) {
  return {std::clamp(c.r, 0.0, 1.0), std::clamp(c.g, 0.0, 1.0), std::clamp(c.b, 0.0, 1.0)};
}

// Uniform scale times rotation (plus translation): a sphere stays a sphere of radius r*s.
bool is_similarity(const Matrix34& m, double& s) {
  const Vec3 c0(m.m[0][0], m.m[1][0], m.m[2][0]);
  const Vec3 c1(m.m[0][1], m.m[1][1], m.m[2][1]);
  const Vec3 c2(m.m[0][2], m.m[1][2], m.m[2][2]);
  const double s2 = dot(c0, c0), tol = 1e-12 * s2;
  if (std::abs(dot(c1, c1) - s2) > tol || std::abs(dot(c2, c2) - s2) > tol) return false;
  if (std::abs(dot(c0, c1)) > tol || std::abs(dot(c1, c2)) > tol || std::abs(dot(c0, c2)) > tol) {
    return false;
  }
  s = std::sqrt(s2);
  return true;
}

bool is_axis_aligned(const Matrix34& m) {
  return m.m[0][1] == 0 && m.m[0][2] == 0 && m.m[1][0] == 0 && m.m[1][2] == 0 &&
         m.m[2][0] == 0 && m.m[2][1] == 0;
}

}  // namespace

World::World(const Scene& scene, int width, int height)
    : camera_(scene.camera, width, height) {
  std::set<std::string> features;
  if (scene.globals.assumed_gamma && *scene.globals.assumed_gamma != 1) {
    gamma_ = *scene.globals.assumed_gamma;
    features.insert("assumed_gamma");
  }
  ambient_light_ = scene.globals.ambient_light;
  max_trace_level_ = scene.globals.max_trace_level.value_or(0);
  background_ = linear(scene.background);
  if (scene.camera.aperture > 0) features.insert("depth_of_field");
  for (const LightSpec& l : scene.lights) {
    lights_.push_back({l.position, linear(l.color), l.fade_distance, l.fade_power, l.shadowless});
    features.insert("point_lights");
    if (l.fade_distance > 0 && l.fade_power > 0) features.insert("light_fade");
    if (l.shadowless) features.insert("shadowless_lights");
  }

  for (const ObjectNode& o : scene.objects) add_object(o, Transform{}, nullptr, nullptr, false);

  std::vector<Bounds> bounds;
  bounds.reserve(primitives_.size());
  for (const Primitive& p : primitives_) bounds.push_back(primitive_bounds(p, transforms_));
  std::vector<std::uint32_t> order;
  bvh_.build(bounds, order);
  std::vector<Primitive> sorted;
  sorted.reserve(order.size());
  for (std::uint32_t i : order) sorted.push_back(primitives_[i]);
  primitives_ = std::move(sorted);

  for (const auto* list : {&primitives_, &planes_}) {
    for (const Primitive& p : *list) {
      const Material& m = materials_[p.material];
      if (!p.casts_shadow || !m.transmission.is_black()) opaque_shadows_ = false;
      switch (p.type) {
        case ShapeType::Sphere: features.insert("spheres"); break;
        case ShapeType::TransformedSphere: features.insert("spheres"); features.insert("transforms"); break;
        case ShapeType::Box: features.insert("boxes"); break;
        case ShapeType::TransformedBox: features.insert("boxes"); features.insert("transforms"); break;
        case ShapeType::Triangle: features.insert("triangles"); break;
        case ShapeType::Plane: features.insert("planes"); break;
      }
      if (!p.casts_shadow) features.insert("no_shadow");
      if (!m.mirror.is_black()) features.insert("reflection");
      if (!m.phong.is_black()) features.insert("phong");
      if (!m.emission.is_black()) features.insert("ambient");
      if (!m.transmission.is_black()) features.insert(m.ior != 1 ? "refraction" : "transparency");
    }
  }
  features_.assign(features.begin(), features.end());
}

// POV-Ray's assumed_gamma: colours in the file are gamma-encoded with it; the tracer is linear.
Color World::linear(Color c) const {
  if (gamma_ == 1) return c;
  auto f = [&](double v) { return v > 0 ? std::pow(v, gamma_) : v; };
  return {f(c.r), f(c.g), f(c.b)};
}

std::uint32_t World::material_for(const Texture* texture, const Interior* interior) {
  const std::pair<const void*, const void*> key{texture, interior};
  if (auto it = material_index_.find(key); it != material_index_.end()) return it->second;
  const Texture tex = texture ? *texture : Texture{};
  const Pigment& pg = tex.pigment;
  const Finish& fin = tex.finish;
  const Color rgb = linear(pg.rgb);
  const double filter = std::clamp(pg.filter, 0.0, 1.0);
  const double transmit = std::clamp(pg.transmit, 0.0, 1.0 - filter);
  const double opacity = 1 - filter - transmit;
  const Color r = clamp01(fin.reflection);
  const Color keep = Color(1) - r;  // what reflection leaves for the other lobes

  // Reflection is mixed in first, with weight r; the rest splits by filter and transmit
  // into the opaque part (diffuse) and the transmitted part. Emission and the phong
  // highlight are added as POV-Ray adds them: ambient fades with transparency, phong does
  // not (glass keeps its highlights), and neither is reduced by reflection.
  Material m;
  m.emission = rgb * (fin.ambient * ambient_light_ + fin.emission) * opacity;
  m.diffuse = rgb * keep * (std::max(0.0, fin.diffuse) * opacity);
  m.phong = Color(std::max(0.0, fin.phong));
  m.phong_size = fin.phong_size;
  m.mirror = r;
  m.transmission = (rgb * filter + Color(transmit)) * keep;
  m.ior = interior ? interior->ior : 1;
  const double wd = m.diffuse.average(), wm = m.mirror.average(), wt = m.transmission.average();
  const double sum = wd + wm + wt;
  if (sum > 0) {
    m.p_diffuse = wd / sum;
    m.p_mirror = wm / sum;
    m.p_transmission = wt / sum;
  }
  materials_.push_back(m);
  const auto index = static_cast<std::uint32_t>(materials_.size() - 1);
  material_index_[key] = index;
  return index;
}

void World::add_object(const ObjectNode& o, const Transform& parent, const Texture* texture,
                       const Interior* interior, bool no_shadow) {
  const Transform xf = parent * o.transform;
  // A union's texture and interior apply to the children that have none of their own.
  if (o.texture) texture = &*o.texture;
  if (o.interior) interior = &*o.interior;
  no_shadow = no_shadow || o.no_shadow;
  if (o.kind == ObjectNode::Kind::Union) {
    for (const ObjectNode& c : o.children) add_object(c, xf, texture, interior, no_shadow);
    return;
  }
  Primitive p;
  p.material = material_for(texture, interior);
  p.casts_shadow = !no_shadow;
  auto keep_transform = [&] {
    transforms_.push_back(xf);
    p.transform = static_cast<std::int32_t>(transforms_.size() - 1);
  };
  switch (o.kind) {
    case ObjectNode::Kind::Sphere: {
      double s = 1;
      if (is_similarity(xf.fwd, s)) {
        p.type = ShapeType::Sphere;
        p.a = xf.point(o.a);
        p.radius = o.radius * s;
      } else {
        p.type = ShapeType::TransformedSphere;
        p.a = o.a;
        p.radius = o.radius;
        keep_transform();
      }
      primitives_.push_back(p);
      break;
    }
    case ObjectNode::Kind::Box: {
      const Vec3 lo = vmin(o.a, o.b), hi = vmax(o.a, o.b);
      if (is_axis_aligned(xf.fwd)) {
        p.type = ShapeType::Box;
        const Vec3 a = xf.point(lo), b = xf.point(hi);
        p.a = vmin(a, b);
        p.b = vmax(a, b);
      } else {
        p.type = ShapeType::TransformedBox;
        p.a = lo;
        p.b = hi;
        keep_transform();
      }
      primitives_.push_back(p);
      break;
    }
    case ObjectNode::Kind::Triangle: {
      p.type = ShapeType::Triangle;
      p.a = xf.point(o.a);
      p.b = xf.point(o.b);
      p.c = xf.point(o.c);
      if (length(cross(p.b - p.a, p.c - p.a)) > 0) primitives_.push_back(p);  // drop degenerate
      break;
    }
    case ObjectNode::Kind::Plane: {
      p.type = ShapeType::Plane;
      p.a = normalize(xf.normal(o.a));
      p.radius = dot(p.a, xf.point(o.a * o.radius));
      planes_.push_back(p);
      break;
    }
    case ObjectNode::Kind::Union: break;
  }
}

bool World::intersect(const Ray& ray, double tmax, Hit& hit) const {
  double best = tmax;
  const Primitive* found = nullptr;
  bvh_.traverse(ray, best, [&](std::uint32_t i, double& limit) {
    const double t = builtin::intersect(primitives_[i], transforms_, ray, limit);
    if (t < limit) {
      limit = t;
      found = &primitives_[i];
    }
    return false;
  });
  for (const Primitive& p : planes_) {
    const double t = builtin::intersect(p, transforms_, ray, best);
    if (t < best) {
      best = t;
      found = &p;
    }
  }
  if (!found) return false;
  hit.t = best;
  hit.primitive = found;
  hit.point = ray.o + ray.d * best;
  hit.normal = surface_normal(*found, transforms_, hit.point);
  return true;
}

Color World::visibility(Vec3 from, Vec3 to) const {
  Vec3 d = to - from;
  double dist = length(d);
  Ray ray{from, d / dist};
  if (opaque_shadows_) {
    bool blocked = false;
    double limit = dist;
    bvh_.traverse(ray, limit, [&](std::uint32_t i, double& tmax) {
      blocked = builtin::intersect(primitives_[i], transforms_, ray, tmax) < tmax;
      return blocked;
    });
    if (blocked) return Color(0);
    for (const Primitive& p : planes_) {
      if (builtin::intersect(p, transforms_, ray, dist) < dist) return Color(0);
    }
    return Color(1);
  }
  // Walk through the surfaces between the two points, attenuating at each.
  Color through(1);
  for (int crossings = 0; crossings < 64; ++crossings) {
    Hit h;
    if (!intersect(ray, dist, h)) return through;
    if (h.primitive->casts_shadow) {
      through *= materials_[h.primitive->material].transmission;
      if (through.is_black()) return through;
    }
    const Vec3 side = dot(ray.d, h.normal) > 0 ? h.normal : -h.normal;
    ray.o = h.point + side * ray_offset(h.point);
    d = to - ray.o;
    dist = length(d);
    if (dot(d, ray.d) <= 0) return through;  // stepped past the light
    ray.d = d / dist;
  }
  return Color(0);
}

}  // namespace dispatcher::builtin
