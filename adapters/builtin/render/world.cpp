#include "adapters/builtin/render/world.h"

#include "adapters/builtin/render/microfacet.h"
#include "adapters/builtin/render/sampling.h"
#include "adapters/engine.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>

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
  return m.m[0][1] == 0 && m.m[0][2] == 0 && m.m[1][0] == 0 && m.m[1][2] == 0 && m.m[2][0] == 0 &&
         m.m[2][1] == 0;
}

double srgb_decode(double v) {
  return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

// POV-Ray's spotlight edge: 0 below `low`, 1 above `high`, a smooth cubic between.
double cubic_spline(double low, double high, double pos) {
  if (pos < low) return 0;
  if (pos >= high) return 1;
  pos = (pos - low) / (high - low);
  return (3 - 2 * pos) * pos * pos;
}

}  // namespace

double Light::shaped_attenuation(Vec3 to_light, double d) const {
  double a = 1;
  if (spotlight) {
    const double c = -dot(to_light, direction);
    if (c <= 0) return 0;
    a = std::pow(c, tightness);
    if (cos_radius > 0 && c < cos_radius) a *= cubic_spline(cos_falloff, cos_radius, c);
  }
  // POV-Ray 3.7.0 fades only when both are set (a fade_distance of 0 means no fading).
  if (a > 0 && fade_power > 0 && std::abs(fade_distance) >= 1e-10) {
    a *= 2 / (1 + std::pow(d / fade_distance, fade_power));
  }
  return a;
}

Vec3 Light::toward(Vec3 point, double& dist) const {
  if (parallel) {
    dist = dot(position - point, -direction);
    return -direction;
  }
  const Vec3 l = position - point;
  dist = length(l);
  return dist > 0 ? l / dist : l;
}

Vec3 Light::shadow_target(Vec3 point) const {
  if (!parallel) return position;
  return point - direction * std::max(dot(position - point, -direction), 0.0);
}

Vec3 Light::point(double u, double v) const {
  if (!area || (size1 <= 1 && size2 <= 1)) return position;
  u -= 0.5;
  v -= 0.5;
  if (circular) {
    double dx, dy;
    sample_disk(u + 0.5, v + 0.5, dx, dy);
    u = dx * 0.5;
    v = dy * 0.5;
  }
  return position + axis1 * (size1 > 1 ? u : 0) + axis2 * (size2 > 1 ? v : 0);
}

Color InteriorRecord::fade(double d, bool shadow) const {
  // Refracted rays fade whenever a distance is set; shadow rays also need a power (POV-Ray).
  if (!(std::abs(fade_distance) > 1e-10) || (shadow && !(fade_power > 0))) return Color(1);
  if (fade_power >= 1000) {
    const Color k = (Color(1) - fade_colour) * (-d / fade_distance);
    return {std::exp(k.r), std::exp(k.g), std::exp(k.b)};
  }
  const double att = 1 + std::pow(d / fade_distance, fade_power);
  return fade_colour + (Color(1) - fade_colour) / att;
}

// What a child inherits from the objects around it.
struct World::Inherited {
  const Texture* texture = nullptr;  // with its pigment placed by `texture_world`
  Transform texture_world;
  const Texture* inside = nullptr;  // interior_texture, placed by `inside_world`
  Transform inside_world;
  std::int64_t interior = -1;  // index into interiors_, -1: none yet
  const Interior* interior_spec = nullptr;
  Transform interior_place;  // the frame interior_spec's media were given in
  bool hollow = false;
  std::uint8_t flags = kCastsShadow;
  bool invert = false;
  bool in_csg = false;  // inside an intersection, difference or merge
};

World::Bytes World::bytes_for(const Scene& scene) {
  std::uint64_t top = 0, all = 0, normals = 0, transforms = 0, top_triangles = 0;
  // `nested`: inside CSG, where children live in their node, not in the BVH.
  auto count = [&](auto& self, const ObjectNode& o, bool nested) -> void {
    ++transforms;
    if (o.kind == ObjectNode::Kind::Mesh && o.mesh) {
      const std::uint64_t n = o.mesh->triangles.size();
      all += n, top += nested ? 0 : n, top_triangles += nested ? 0 : n;
      for (const auto& t : o.mesh->triangles)
        normals += (t.n[0] >= 0 ? 3 : 0) + (t.uv[0] >= 0 ? 3 : 0);  // and uv coordinates
    } else {
      ++all, top += nested ? 0 : 1;
      normals += o.kind == ObjectNode::Kind::SmoothTriangle ? 3 : 0;
    }
    for (const ObjectNode& c : o.children) self(self, c, true);
    for (const ObjectNode& c : o.clipped_by) self(self, c, true);
    if (o.kind == ObjectNode::Kind::Poly)  // add_limited keeps them
      for (const ObjectNode& c : o.bounded_by) self(self, c, true);
  };
  for (const ObjectNode& o : scene.objects) count(count, o, false);
  Bytes b;
  b.geometry = all * (2 * sizeof(Primitive) + sizeof(Bounds)) + normals * sizeof(Vec3) +
               transforms * sizeof(Transform);
  // Counted as if the BVH held every triangle and Embree too (a mesh that Embree traces may
  // still leave some to the BVH).
  b.bvh = BVH::bytes_for(top);
  if (top_triangles >= EmbreeTriangles::kMinTriangles) {
    b.bvh += EmbreeTriangles::bytes_for(top_triangles);
  }
  return b;
}

World::World(const Scene& scene, int width, int height, MeshTracing tracing)
    : camera_(scene.camera, width, height) {
  std::set<std::string> features;
  gamma_correction_ = scene.gamma_correction();
  // Without any #version POV-Ray 3.7 renders as 3.6 did (and says so).
  legacy_ = !scene.version_given || scene.version < 3.7 - 1e-9;
  if (scene.globals.assumed_gamma && *scene.globals.assumed_gamma != 1) {
    gamma_ = *scene.globals.assumed_gamma;
    features.insert("assumed_gamma");
  }
  color_space_.gamma_correction = gamma_correction_;
  color_space_.assumed_gamma = scene.globals.assumed_gamma.value_or(1.0);
  ambient_light_ = scene.globals.ambient_light;
  irid_wavelength_ = scene.globals.irid_wavelength;
  max_trace_level_ = scene.globals.max_trace_level.value_or(0);
  adc_bailout_ = scene.globals.adc_bailout.value_or(1.0 / 255);
  background_raw_ = scene.background;
  background_ = linear(scene.background.rgb);
  if (scene.sky_sphere) {
    sky_ = scene.sky_sphere;
    for (const Pigment& p : sky_->pigments) {
      sky_to_pattern_.push_back((sky_->transform * p.transform).inv);
      if (const char* n = own_noise_in(p)) own_noise_.insert(n);
    }
    features.insert("sky_sphere");
  }
  for (const FogSpec& f : scene.fogs) {
    if (std::abs(f.distance) <= 1e-10) continue;  // POV-Ray skips a fog of distance 0
    fogs_.push_back(f);
    if (f.turbulence.x != 0 || f.turbulence.y != 0 || f.turbulence.z != 0)
      own_noise_.insert("fog turbulence");
  }
  if (!fogs_.empty()) features.insert("fog");
  for (const MediaSpec& m : scene.media) atmosphere_.emplace_back(m, Transform{});
  for (const MediaRecord& m : atmosphere_) atmosphere_refs_.push_back(&m);
  has_media_ = !atmosphere_.empty();
  if (scene.camera.aperture > 0) features.insert("depth_of_field");
  if (scene.camera.type == CameraSpec::Type::Orthographic) features.insert("orthographic");
  if (scene.camera.type != CameraSpec::Type::Orthographic &&
      scene.camera.type != CameraSpec::Type::Perspective)
    features.insert("wide_camera");
  for (const LightSpec& l : scene.lights) {
    Light light;
    light.position = l.position;
    light.raw = l.color;
    light.color = linear(l.color);
    light.fade_distance = l.fade_distance;
    light.fade_power = l.fade_power;
    light.shadowless = l.shadowless;
    light.media_interaction = l.media_interaction;
    light.media_attenuation = l.media_attenuation;
    light.spotlight = l.spotlight;
    light.parallel = l.parallel;
    if (l.parallel) {
      const Vec3 d = l.point_at - l.position;
      if (length(d) > 1e-10) light.direction = normalize(d);
      features.insert("parallel_lights");
    }
    if (l.spotlight) {
      const Vec3 d = l.point_at - l.position;
      if (length(d) > 1e-10) light.direction = normalize(d);
      const double deg = std::numbers::pi / 180;
      light.cos_radius = std::cos(l.spot_radius * deg);
      light.cos_falloff = std::cos(l.spot_falloff * deg);
      light.tightness = l.tightness;
      features.insert("spotlights");
    }
    if (l.area) {
      light.area = true;
      light.axis1 = l.axis1;
      light.axis2 = l.axis2;
      light.size1 = l.size1;
      light.size2 = l.size2;
      light.adaptive = l.adaptive;
      light.jitter = l.jitter;
      if (l.jitter) features.insert("jittered_area_lights");  // POV-Ray's jitter is its own
      light.circular = l.circular;
      light.orient = l.orient;
      // With one point there is nothing to aim differently.
      light.area_illumination = l.area_illumination && (l.size1 > 1 || l.size2 > 1);
      if (light.area_illumination) features.insert("area_illumination");
      features.insert("area_lights");
    }
    lights_.push_back(light);
    features.insert("point_lights");
    if (l.fade_power > 0) features.insert("light_fade");
    if (l.shadowless) features.insert("shadowless_lights");
  }

  for (const ObjectNode& o : scene.objects) {
    Inherited in;
    if (!o.texture) {
      in.texture = &scene.default_texture;
      in.texture_world = scene.default_texture.pigment.transform;
    }
    add_object(o, Transform{}, in, nullptr);
  }

  // Many world-space triangles go to Embree, at the end of the list; the rest to the BVH.
  auto world_triangle = [](const Primitive& p) {
    return (p.type == ShapeType::Triangle || p.type == ShapeType::SmoothTriangle) &&
           p.transform < 0;
  };
  double largest = 0;
  for (const Primitive& p : primitives_) {
    if (world_triangle(p)) largest = std::max(largest, EmbreeTriangles::largest(p));
  }
  auto embree_traces = [&](const Primitive& p) {
    return world_triangle(p) && EmbreeTriangles::takes(p, largest);
  };
  meshes_from_ = primitives_.size();
  if (tracing == MeshTracing::Auto &&
      std::count_if(primitives_.begin(), primitives_.end(), embree_traces) >=
          static_cast<std::ptrdiff_t>(EmbreeTriangles::kMinTriangles) &&
      EmbreeTriangles::available()) {
    meshes_from_ = static_cast<std::size_t>(
        std::stable_partition(primitives_.begin(), primitives_.end(),
                              [&](const Primitive& p) { return !embree_traces(p); }) -
        primitives_.begin());
  }
  std::vector<Bounds> bounds;
  bounds.reserve(primitives_.size());
  for (const Primitive& p : primitives_) bounds.push_back(primitive_bounds(p, geometry_));
  if (!bounds.empty()) {
    Bounds all;
    for (const Bounds& b : bounds) all.extend(b);
    all.extend(camera_.location());
    const Vec3 side = all.hi - all.lo;
    const double largest = std::max({side.x, side.y, side.z});
    if (std::isfinite(largest) && largest > 0) extent_ = largest;
  }
  bounds.resize(meshes_from_);
  std::vector<std::uint32_t> order;
  bvh_.build(bounds, order);
  std::vector<Primitive> sorted;
  sorted.reserve(primitives_.size());
  for (std::uint32_t i : order) sorted.push_back(primitives_[i]);
  sorted.insert(sorted.end(), primitives_.begin() + static_cast<std::ptrdiff_t>(meshes_from_),
                primitives_.end());
  primitives_ = std::move(sorted);
  bvh_.store_primitives({primitives_.data(), meshes_from_});
  meshes_.build(primitives_.data() + meshes_from_, primitives_.size() - meshes_from_, largest);

  // The objects the camera starts inside, in scene order (POV-Ray's container state).
  const Vec3 eye = camera_.location();
  for (const auto* list : {&primitives_, &unbounded_}) {
    for (const Primitive& p : *list) {
      if (inside(p, geometry_, eye) && std::find(camera_interiors_.begin(), camera_interiors_.end(),
                                                 p.interior) == camera_interiors_.end()) {
        camera_interiors_.push_back(p.interior);
      }
    }
  }

  auto describe = [&](const Primitive& p, auto&& self) -> void {
    switch (p.type) {
      case ShapeType::Sphere:
        features.insert("spheres");
        break;
      case ShapeType::TransformedSphere:
        features.insert("spheres");
        features.insert("transforms");
        break;
      case ShapeType::Box:
        features.insert("boxes");
        break;
      case ShapeType::TransformedBox:
        features.insert("boxes");
        features.insert("transforms");
        break;
      case ShapeType::Triangle:
        features.insert("triangles");
        break;
      case ShapeType::SmoothTriangle:
        features.insert("smooth_triangles");
        break;
      case ShapeType::Plane:
        features.insert("planes");
        break;
      case ShapeType::Cylinder:
        features.insert("cylinders");
        break;
      case ShapeType::Cone:
        features.insert("cones");
        break;
      case ShapeType::Disc:
        features.insert("discs");
        break;
      case ShapeType::Torus:
        features.insert("tori");
        break;
      case ShapeType::Poly:
        features.insert("polynomial_surfaces");
        break;
      case ShapeType::Glyph:
        features.insert("text");
        break;
      case ShapeType::Prism:
        features.insert("prisms");
        break;
      case ShapeType::Lathe:
        features.insert("lathes");
        break;
      case ShapeType::Sor:
        features.insert("surfaces_of_revolution");
        break;
      case ShapeType::Superellipsoid:
        features.insert("superellipsoids");
        break;
      case ShapeType::Blob:
        features.insert("blobs");
        break;
      case ShapeType::HeightField:
        features.insert("height_fields");
        break;
      case ShapeType::Polygon:
        features.insert("polygons");
        break;
      case ShapeType::Isosurface:
        features.insert("isosurfaces");
        if (const char* n = own_noise_in(*geometry_.isosurfaces[p.extra]->function))
          own_noise_.insert(n);
        break;
      case ShapeType::JuliaFractal:
        features.insert("julia_fractals");
        break;
      case ShapeType::Csg:
        features.insert("csg");
        for (const Primitive& c : geometry_.csg[p.extra].children) self(c, self);
        return;
    }
    const TextureRecord& t = textures_[p.texture];
    const Finish& f = t.finish;
    if (!p.casts_shadow()) features.insert("no_shadow");
    if (!p.casts_shadow() || !t.opaque) opaque_shadows_ = false;
    if (!p.casts_shadow() || !stops_light(p, true)) refractive_shadows_ = false;
    if (t.inside >= 0) {
      features.insert("interior_texture");
      if (!textures_[t.inside].opaque) opaque_shadows_ = false;
      note_own_noise(textures_[t.inside]);
    }
    if (f.reflection.max() > 0) features.insert("reflection");
    if (f.phong > 0) features.insert("phong");
    if (f.specular > 0) features.insert("specular");
    if (f.ambient.max() > 0 || f.emission.max() > 0) features.insert("ambient");
    if (t.below >= 0) features.insert("layered_textures");
    for (const TextureRecord* l = &t; l; l = below(*l))
      if (!l->pigment.is_solid()) features.insert("patterns");
    note_own_noise(t);
    // Classic terms the path model does not model (the engine notes them for path jobs).
    if (microfacet_alpha(f) > 0) {
      features.insert("microfacet");  // its metallic or Fresnel reflection is modelled
      if (f.metallic != 0) features.insert("metallic");
    } else {
      if (f.metallic != 0 || f.reflect_metallic != 0) features.insert("metallic");
      if (f.fresnel_reflection) features.insert("fresnel_reflection");
    }
    if (f.reflection_min.r != f.reflection.r || f.reflection_min.g != f.reflection.g ||
        f.reflection_min.b != f.reflection.b) {
      features.insert("variable_reflection");
    }
    if (f.reflection_exponent != 1) features.insert("reflection_exponent");
    if (f.crand > 0) features.insert("crand");
    if (f.irid > 0) features.insert("irid");
    if (f.irid > 0 && f.irid_turbulence != 0) own_noise_.insert("irid turbulence");
    if (interiors_[p.interior].caustics != 0) features.insert("caustics");
    if (interiors_[p.interior].fade_distance != 0) features.insert("interior_fade");
    if (!t.opaque) features.insert(interiors_[p.interior].ior != 1 ? "refraction" : "transparency");
  };
  for (const auto* list : {&primitives_, &unbounded_})
    for (const Primitive& p : *list) describe(p, describe);
  if (has_normals_) features.insert("normal_patterns");
  if (has_media_) features.insert("media");
  auto media_noise = [&](const std::vector<MediaRecord>& media) {
    for (const MediaRecord& m : media)
      for (const Pigment& d : m.spec.density)
        if (const char* n = own_noise_in(d)) own_noise_.insert(n);
  };
  media_noise(atmosphere_);
  for (const InteriorRecord& in : interiors_) media_noise(in.media);
  if (!own_noise_.empty()) features.insert("own_noise_patterns");
  if (scene.rand) features.insert("own_random_numbers");
  features_.assign(features.begin(), features.end());
}

// POV-Ray's assumed_gamma: colours in the file are gamma-encoded with it; the path tracer is
// linear.
Color World::linear(Color c) const {
  if (gamma_ == 1) return c;
  auto f = [&](double v) { return v > 0 ? std::pow(v, gamma_) : v; };
  return {f(c.r), f(c.g), f(c.b)};
}

Color World::output_linear(Color w) const {
  auto f = [&](double v) {
    if (!(v > 0)) return 0.0;
    if (!gamma_correction_) return srgb_decode(std::min(v, 1.0));  // written as it is
    return gamma_ == 1 ? v : std::pow(v, gamma_);
  };
  return {f(w.r), f(w.g), f(w.b)};
}

// A layered texture is one record per layer, linked from the top down. Layers under an opaque
// one never show and are left out.
std::uint32_t World::texture_for(const Texture& texture, const Transform& world_pigment) {
  const std::uint32_t top = layer_for(texture, world_pigment);
  // Where the layers' patterns go: the top pigment's own transform undone, each layer's done.
  const Transform placed = world_pigment * texture.pigment.transform.inverted();
  std::uint32_t above = top;
  bool opaque = textures_[top].opaque;
  for (const Texture& layer : texture.under) {
    if (opaque) break;
    const std::uint32_t r = layer_for(layer, placed * layer.pigment.transform);
    textures_[above].below = static_cast<std::int32_t>(r);
    opaque = textures_[r].opaque;
    above = r;
  }
  if (textures_[top].below >= 0) {
    // Light passes the whole stack only where no layer is opaque; the path model evaluates
    // the stack per hit.
    textures_[top].opaque = opaque;
    textures_[top].solid = false;
    materials_[top] = Material{};
  }
  return top;
}

std::uint32_t World::with_inside(std::uint32_t record, const Inherited& in) {
  if (!in.inside) return record;
  const std::uint32_t inside = texture_for(*in.inside, in.inside_world);
  textures_[record].inside = static_cast<std::int32_t>(inside);
  return record;
}

std::uint32_t World::layer_for(const Texture& texture, const Transform& world_pigment) {
  if (texture.patterned()) {
    // The entries are placed as layers are: the pattern's own transform undone, theirs done.
    const Transform placed = world_pigment * texture.pigment.transform.inverted();
    TextureRecord r;
    r.pigment = texture.pigment;
    r.uv = texture.pigment.uv_mapping;
    r.to_pattern = r.uv ? texture.pigment.transform.inv : world_pigment.inv;
    r.solid = false;
    for (const TextureMapEntry& e : texture.map) {
      const std::uint32_t child = texture_for(e.texture, placed * e.texture.pigment.transform);
      r.map.push_back({e.value, child});
    }
    for (const TextureRecord::Entry& e : r.map) {
      const TextureRecord& c = textures_[e.texture];
      r.opaque = r.opaque && c.opaque;
      for (const TextureRecord* l = &c; l; l = below(*l))
        r.entries_uv = r.entries_uv || l->uv || l->normal_uv || l->entries_uv;
    }
    textures_.push_back(r);
    materials_.push_back(Material{});
    return static_cast<std::uint32_t>(textures_.size() - 1);
  }
  TextureRecord r;
  r.pigment = texture.pigment;
  // uv-mapped patterns are placed in uv space by their own transforms alone.
  r.uv = texture.pigment.uv_mapping;
  r.to_pattern = r.uv ? texture.pigment.transform.inv : world_pigment.inv;
  r.finish = texture.finish;
  r.solid = texture.pigment.is_solid();
  r.opaque = pigment_is_opaque(texture.pigment);
  // A normal without a pattern (#default's bump_size alone) tilts nothing.
  if (texture.normal && !texture.normal->pattern.is_solid()) {
    // The normal's transforms relative to the pigment's, on top of where the pigment went.
    const Transform& own = texture.pigment.transform;
    const Transform undo_pigment{own.inv, own.fwd};
    r.normal = texture.normal;
    r.normal_uv = texture.normal->pattern.uv_mapping;
    r.normal_space = r.normal_uv ? texture.normal->pattern.transform
                                 : world_pigment * undo_pigment * texture.normal->pattern.transform;
    has_normals_ = true;
  }
  textures_.push_back(r);
  const InteriorRecord none;
  materials_.push_back(r.solid ? make_material({texture.pigment.rgb, texture.pigment.filter,
                                                texture.pigment.transmit},
                                               texture.finish, none)
                               : Material{});
  return static_cast<std::uint32_t>(textures_.size() - 1);
}

std::uint32_t World::interior_for(const Interior* interior, bool hollow, const Transform& place) {
  if (interior) {
    auto it = interior_index_.find({interior, hollow});
    if (it != interior_index_.end()) return it->second;
  }
  InteriorRecord r;
  r.hollow = hollow;
  if (interior) {
    r.ior = interior->ior;
    r.caustics = interior->caustics;
    r.fade_distance = interior->fade_distance;
    r.fade_power = interior->fade_power;
    r.fade_colour = interior->fade_colour;
    for (const MediaSpec& m : interior->media) r.media.emplace_back(m, place);
    has_media_ = has_media_ || !r.media.empty();
  }
  interiors_.push_back(r);
  const auto index = static_cast<std::uint32_t>(interiors_.size() - 1);
  if (interior) interior_index_[{interior, hollow}] = index;
  return index;
}

TextureBlend World::blend_of(const TextureRecord& t, const Primitive& leaf, Vec3 point) const {
  TextureBlend b;
  const Vec3 at = t.to_pattern.point(t.uv ? uv_at(leaf, point) : point);
  if (t.pigment.pattern == Pigment::Pattern::Average) {
    double total = 0;
    for (const TextureRecord::Entry& e : t.map) total += e.value;
    for (const TextureRecord::Entry& e : t.map) {
      if (b.count == static_cast<int>(kMaxAverageEntries)) break;
      b.texture[b.count] = &textures_[e.texture];
      b.weight[b.count++] = total != 0 ? e.value / total : 0;
    }
    return b;
  }
  if (t.pigment.is_list()) {
    b.texture[0] = &textures_[t.map[list_index(t.pigment, at)].texture];
    b.weight[0] = 1;
    b.count = 1;
    return b;
  }
  const auto [i, w] = map_place(t.map, pattern_value(t.pigment, at));
  b.texture[0] = &textures_[t.map[i].texture];
  b.weight[0] = w;
  b.count = 1;
  if (w < 1 && i > 0) {
    b.texture[1] = &textures_[t.map[i - 1].texture];
    b.weight[1] = 1 - w;
    b.count = 2;
  } else {
    b.weight[0] = 1;
  }
  return b;
}

RGBFT World::pigment_of(const TextureRecord& t, const Primitive& leaf, Vec3 point) const {
  if (t.solid) return {t.pigment.rgb, t.pigment.filter, t.pigment.transmit};
  const Vec3 at = t.uv ? uv_at(leaf, point) : point;
  return evaluate_pigment(t.pigment, t.to_pattern.point(at), color_space_);
}

Vec3 World::uv_at(const Primitive& leaf, Vec3 point) const {
  switch (leaf.type) {
    case ShapeType::Triangle:
    case ShapeType::SmoothTriangle: {
      if (leaf.uv == kNoUv) return {0, 0, 0};
      // The point's barycentric weights (it lies in the triangle's plane, or near it).
      const Vec3 e1 = leaf.b - leaf.a, e2 = leaf.c - leaf.a, q = point - leaf.a;
      const Vec3 n = cross(e1, e2);
      const double inv = 1 / dot(n, n);
      const double wb = dot(cross(q, e2), n) * inv, wc = dot(cross(e1, q), n) * inv;
      const Vec3* uv = &geometry_.uvs[leaf.uv];
      return uv[0] * (1 - wb - wc) + uv[1] * wb + uv[2] * wc;
    }
    case ShapeType::Sphere:
    case ShapeType::TransformedSphere: {
      const Vec3 local = leaf.type == ShapeType::Sphere
                             ? point
                             : geometry_.transforms[leaf.transform].inv.point(point);
      const Vec3 d = local - leaf.a;
      const double len = length(d);
      if (!(len > 0)) return {0, 0, 0};
      // u: the angle about y from +x towards +z; v: from the south pole (0) to the north (1).
      double u = std::atan2(d.z, d.x) / (2 * std::numbers::pi);
      if (u < 0) u += 1;
      const double v = 0.5 + std::asin(std::clamp(d.y / len, -1.0, 1.0)) / std::numbers::pi;
      return {u, v, 0};
    }
    default:
      return {0, 0, 0};  // the parser refuses uv_mapping on the other shapes
  }
}

RGBFT World::pigment_at(const Primitive& p, Vec3 point) const {
  return stack_pigment(textures_[p.texture], p, point);
}

RGBFT World::stack_pigment(const TextureRecord& top, const Primitive& p, Vec3 point) const {
  if (!top.map.empty()) {
    const TextureBlend b = blend_of(top, p, point);
    RGBFT sum{Color(0), 0, 0};
    for (int i = 0; i < b.count; ++i) {
      const RGBFT c = stack_pigment(*b.texture[i], p, point);
      sum.rgb += c.rgb * b.weight[i];
      sum.filter += c.filter * b.weight[i];
      sum.transmit += c.transmit * b.weight[i];
    }
    return sum;
  }
  if (top.below < 0) return pigment_of(top, p, point);
  // Each layer shows through the ones above it: its opaque part, filtered by them.
  Color seen(0), through(1);
  for (const TextureRecord* t = &top; t; t = below(*t)) {
    const RGBFT c = pigment_of(*t, p, point);
    const double f = std::clamp(c.filter, 0.0, 1.0);
    const double tr = std::clamp(c.transmit, 0.0, 1.0 - f);
    seen += through * c.rgb * (1 - f - tr);
    through *= c.rgb * f + Color(tr);
  }
  const double transmit = std::clamp(greyscale(through), 0.0, 1.0);
  return {transmit < 1 ? seen / (1 - transmit) : Color(0), 0, transmit};
}

Vec3 World::shading_normal(const TextureRecord& t, const Primitive& leaf, Vec3 point,
                           Vec3 n) const {
  if (!t.normal) return n;
  if (!t.normal_uv) return perturbed_normal(*t.normal, t.normal_space, point, n);
  // The pattern's slope along the surface, through the uv coordinates of points around it.
  return perturbed_normal_along(
      *t.normal, [&](Vec3 p) { return t.normal_space.inv.point(uv_at(leaf, p)); }, point, n);
}

Material World::material_at(const Primitive& p, Vec3 point) const {
  return material_of(textures_[p.texture], p, point);
}

Material World::material_of(const TextureRecord& t, const Primitive& p, Vec3 point) const {
  if (!t.map.empty()) {
    // A patterned texture: its entries' materials mixed by their weights.
    const TextureBlend b = blend_of(t, p, point);
    Material m = material_of(*b.texture[0], p, point);
    if (b.count == 2) {
      const Material o = material_of(*b.texture[1], p, point);
      const double w = b.weight[0], v = b.weight[1];
      m.emission = m.emission * w + o.emission * v;
      m.diffuse = m.diffuse * w + o.diffuse * v;
      m.phong = m.phong * w + o.phong * v;
      m.phong_size = m.phong_size * w + o.phong_size * v;
      m.specular = m.specular * w + o.specular * v;
      m.specular_exponent = m.specular_exponent * w + o.specular_exponent * v;
      m.mirror = m.mirror * w + o.mirror * v;
      m.transmission = m.transmission * w + o.transmission * v;
      m.alpha = m.alpha * w + o.alpha * v;
      m.coat = w >= v ? m.coat : o.coat;
      set_lobe_probabilities(m);
    }
    return m;
  }
  const std::size_t index = static_cast<std::size_t>(&t - textures_.data());
  Material m =
      t.solid ? materials_[index] : make_material(stack_pigment(t, p, point), t.finish, {});
  m.ior = interiors_[p.interior].ior;
  if (m.coat) {
    m.mirror = Color(dielectric_f0(m.ior));
    set_lobe_probabilities(m);
  }
  return m;
}

namespace {
// A scene of one object (and a default camera).
Scene scene_of(const ObjectNode& object) {
  Scene scene;
  scene.objects.push_back(object);
  return scene;
}
}  // namespace

Bounds object_bounds(const ObjectNode& object) {
  const World world(scene_of(object), 1, 1, MeshTracing::OwnBvh);
  Bounds b;
  if (!world.unbounded_primitives().empty()) {
    constexpr double inf = std::numeric_limits<double>::infinity();
    b.extend(Vec3(-inf));
    b.extend(Vec3(inf));
    return b;
  }
  for (const Primitive& p : world.bounded_primitives())
    b.extend(primitive_bounds(p, world.geometry()));
  return b;
}

ObjectTracer::ObjectTracer(const ObjectNode& object)
    : world_(scene_of(object), 1, 1, MeshTracing::OwnBvh) {}

bool ObjectTracer::trace(Vec3 origin, Vec3 direction, Vec3& point, Vec3& normal) const {
  const double len = length(direction);
  if (!(len > 0)) return false;
  Hit hit;
  if (!world_.intersect(Ray{origin, direction / len}, std::numeric_limits<double>::infinity(), hit))
    return false;
  point = hit.point;
  normal = hit.normal;
  return true;
}

double microfacet_alpha(const Finish& f) {
  if (!(f.specular > 0) || (f.reflect_metallic == 0 && !f.fresnel_reflection)) return 0;
  const double alpha = std::sqrt(2 * f.roughness / (1 + 2 * f.roughness));
  return alpha < kMinAlpha ? 0 : alpha;
}

// The path model's reading of a POV-Ray texture (SUBSET.md, "Material mapping").
Material World::make_material(const RGBFT& pg, const Finish& fin, const InteriorRecord& in) const {
  const Color rgb = linear(pg.rgb);
  const double filter = std::clamp(pg.filter, 0.0, 1.0);
  const double transmit = std::clamp(pg.transmit, 0.0, 1.0 - filter);
  const double opacity = 1 - filter - transmit;
  Material m;
  m.alpha = microfacet_alpha(fin);
  Color r = clamp01(fin.reflection);
  if (m.alpha > 0) {
    // A rough surface: a metallic reflection is a conductor whose f0 is the reflection
    // tinted by the pigment; a Fresnel one is a dielectric, with f0 from the ior (opaque:
    // the coat over the diffuse base, set per hit) or inside the rough dielectric.
    if (fin.reflect_metallic != 0) {
      r = r * (Color(1) + (rgb - Color(1)) * std::clamp(fin.reflect_metallic, 0.0, 1.0));
    } else {
      m.coat = opacity == 1;
      r = Color(0);
    }
  }
  // Reflection is mixed in first, with weight r; the rest splits by filter and transmit
  // into the opaque part (diffuse) and the transmitted part. Emission and the highlights
  // are added as POV-Ray adds them: ambient fades with transparency, highlights do not
  // (glass keeps its highlights), and neither is reduced by reflection. Under a rough
  // reflection the diffuse part is weighed by its Fresnel at each hit instead.
  const Color keep = m.alpha > 0 ? Color(1) : Color(1) - r;
  m.emission = rgb * (fin.ambient * ambient_light_ + fin.emission) * opacity;
  m.diffuse = rgb * keep * (std::max(0.0, fin.diffuse * fin.brilliance_adjust) * opacity);
  m.phong = Color(std::max(0.0, fin.phong));
  m.phong_size = fin.phong_size;
  // A rough surface's highlight is its reflection lobe, lit by the lights through it.
  m.specular = Color(m.alpha > 0 ? 0.0 : std::max(0.0, fin.specular));
  m.specular_exponent = 1 / fin.roughness;
  m.mirror = r;
  m.transmission = (rgb * filter + Color(transmit)) * keep;
  m.ior = in.ior;
  set_lobe_probabilities(m);
  return m;
}

void set_lobe_probabilities(Material& m) {
  const double wd = m.diffuse.average(), wm = m.mirror.average(), wt = m.transmission.average();
  const double sum = wd + wm + wt;
  if (sum > 0) {
    m.p_diffuse = wd / sum;
    m.p_mirror = wm / sum;
    m.p_transmission = wt / sum;
  }
}

void World::note_own_noise(const TextureRecord& t) {
  for (const TextureRecord* l = &t; l; l = below(*l)) {
    if (const char* n = own_noise_in(l->pigment)) own_noise_.insert(n);
    if (l->normal)
      if (const char* n = own_noise_in(*l->normal)) own_noise_.insert(n);
    for (const TextureRecord::Entry& e : l->map) note_own_noise(textures_[e.texture]);
  }
}

void World::add_object(const ObjectNode& o, const Transform& parent, const Inherited& from,
                       std::vector<Primitive>* into) {
  const Transform xf = parent * o.transform;
  const Inherited in = inherit(o, parent, from);
  if (!o.clipped_by.empty()) {
    add_limited(o, xf, in, into, false);
  } else if (o.kind == ObjectNode::Kind::Poly && !o.bounded_by.empty()) {
    add_limited(o, xf, in, into, true);
  } else if (o.is_csg()) {
    add_csg(o, xf, in, into);
  } else if (o.kind == ObjectNode::Kind::Mesh) {
    add_mesh(*o.mesh, xf, in, into);
  } else {
    add_leaf(o, xf, in, into);
  }
}

World::Inherited World::inherit(const ObjectNode& o, const Transform& parent,
                                const Inherited& from) {
  Inherited in = from;
  // A CSG's texture and interior apply to the children that have none of their own.
  if (o.texture) {
    in.texture = &*o.texture;
    in.texture_world = parent * o.texture->pigment.transform;
  }
  if (o.interior_texture) {  // inherited apart from the texture, as POV-Ray does
    in.inside = &*o.interior_texture;
    in.inside_world = parent * o.interior_texture->pigment.transform;
  }
  if (o.hollow) in.hollow = *o.hollow;
  if (o.interior) {
    in.interior_spec = &*o.interior;
    in.interior_place = parent;
  }
  if (o.interior || o.hollow || in.interior < 0) {
    // Every object has an interior in POV-Ray.
    in.interior = interior_for(in.interior_spec, in.hollow, in.interior_place);
  }
  if (o.no_shadow) in.flags &= ~kCastsShadow;
  if (o.no_image) in.flags |= kNoImage;
  if (o.no_reflection) in.flags |= kNoReflection;
  if (o.no_radiosity) in.flags |= kNoRadiosity;
  if (o.double_illuminate) in.flags |= kDoubleIlluminate;
  if (o.inverse) in.invert = !in.invert;
  return in;
}

void World::add_csg(const ObjectNode& o, const Transform& xf, const Inherited& in,
                    std::vector<Primitive>* into) {
  // Unions outside other CSG are flattened into the BVH; everything else becomes a node.
  if (o.kind == ObjectNode::Kind::Union && !in.in_csg && !in.invert) {
    for (const ObjectNode& c : o.children) add_object(c, xf, in, into);
    return;
  }
  CsgNode node;
  switch (o.kind) {
    case ObjectNode::Kind::Union:
      node.op = CsgNode::Op::Union;
      break;
    case ObjectNode::Kind::Merge:
      node.op = CsgNode::Op::Merge;
      break;
    default:
      node.op = CsgNode::Op::Intersection;
      break;
  }
  if (in.invert) {  // De Morgan: the complement of a union is the intersection of complements
    node.op = node.op == CsgNode::Op::Intersection ? CsgNode::Op::Merge : CsgNode::Op::Intersection;
  }
  Inherited child = in;
  child.in_csg = true;
  for (std::size_t i = 0; i < o.children.size(); ++i) {
    Inherited c = child;
    if (o.kind == ObjectNode::Kind::Difference && i > 0) c.invert = !c.invert;
    add_object(o.children[i], xf, c, &node.children);
  }
  add_csg_node(std::move(node), in, into);
}

// An object clipped_by others: a node of the object and its clips, in which the clips only
// decide where the object's crossings are kept (an intersection that shows none of their
// surfaces; inverted, by De Morgan, a merge of the complements).
// An object seen only where its clipped_by objects contain it, or (`bounds`) a polynomial
// with bounded_by: POV-Ray keeps manual bounds on surfaces that have none of their own, and
// tests the surface only along rays that start inside a bound or cross it (so a surface that
// leaves its bound is cut off at the bound's outline, as in POV-Ray's
// objects/quartic/hyptorus.pov).
void World::add_limited(const ObjectNode& o, const Transform& xf, const Inherited& in,
                        std::vector<Primitive>* into, bool bounds) {
  CsgNode node;
  node.op = bounds      ? CsgNode::Op::Bounded
            : in.invert ? CsgNode::Op::Merge
                        : CsgNode::Op::Intersection;
  node.clip_from = 1;
  Inherited child = in;
  child.in_csg = true;
  // The object itself, in the frame `xf` of its clips or bounds: its texture, interior, flags
  // and inversion are already in `in`.
  ObjectNode body = o;
  (bounds ? body.bounded_by : body.clipped_by).clear();
  body.transform = Transform{};
  body.texture.reset();
  body.interior_texture.reset();
  body.interior.reset();
  body.inverse = false;
  add_object(body, xf, child, &node.children);
  Inherited region = child;
  if (bounds) {  // a bound is a region to meet, whichever side the surface shows
    region.invert = false;
    region.flags &= ~kInverse;
  }
  for (const ObjectNode& c : bounds ? o.bounded_by : o.clipped_by)
    add_object(c, xf, region, &node.children);
  add_csg_node(std::move(node), in, into);
}

void World::add_csg_node(CsgNode node, const Inherited& in, std::vector<Primitive>* into) {
  // Bounds: a union's covers its children; an intersection lies inside each child.
  Bounds b;
  if (node.op == CsgNode::Op::Intersection) {
    b.extend(Vec3(-kInfinity));
    b.extend(Vec3(kInfinity));
    for (const Primitive& c : node.children) {
      const Bounds cb = primitive_bounds(c, geometry_);
      b.lo = vmax(b.lo, cb.lo);
      b.hi = vmin(b.hi, cb.hi);
    }
  } else {
    // A Bounded node's surface can be seen beyond its bounds (along rays that met them).
    const std::size_t own = node.op == CsgNode::Op::Bounded ? node.clip_from : node.children.size();
    for (std::size_t i = 0; i < own; ++i) b.extend(primitive_bounds(node.children[i], geometry_));
  }
  node.bounds = b;
  geometry_.csg.push_back(std::move(node));
  Primitive p;
  p.type = ShapeType::Csg;
  p.flags = in.flags & ~kInverse;
  p.texture = 0;  // never read: hits report the leaf
  p.interior = static_cast<std::uint32_t>(in.interior);
  p.extra = static_cast<std::uint32_t>(geometry_.csg.size() - 1);
  // The node carries no inversion of its own: it was pushed into the leaves.
  if (into)
    into->push_back(p);
  else if (b.is_finite())
    primitives_.push_back(p);
  else
    unbounded_.push_back(p);
}

void World::add_mesh(const MeshData& mesh, const Transform& xf, const Inherited& in,
                     std::vector<Primitive>* into) {
  // Inside CSG a mesh is one child (a union of its triangles), so that the other children
  // test against the whole mesh.
  CsgNode group;
  std::vector<Primitive>* out = in.in_csg ? &group.children : into;
  std::vector<std::int64_t> records(mesh.textures.size(), -1);
  std::int64_t own = -1;
  for (const MeshData::Triangle& t : mesh.triangles) {
    Primitive p;
    p.flags = in.flags & ~kInverse;
    p.interior = static_cast<std::uint32_t>(in.interior);
    if (t.texture >= 0) {
      std::int64_t& r = records[t.texture];
      if (r < 0) {
        const Texture& tex = mesh.textures[t.texture];
        r = with_inside(texture_for(tex, xf * tex.pigment.transform), in);
      }
      p.texture = static_cast<std::uint32_t>(r);
    } else {
      if (own < 0) own = with_inside(texture_for(*in.texture, in.texture_world), in);
      p.texture = static_cast<std::uint32_t>(own);
    }
    p.a = xf.point(mesh.vertices[t.v[0]]);
    p.b = xf.point(mesh.vertices[t.v[1]]);
    p.c = xf.point(mesh.vertices[t.v[2]]);
    if (length(cross(p.b - p.a, p.c - p.a)) == 0) continue;
    const Texture& spec = t.texture >= 0 ? mesh.textures[t.texture] : *in.texture;
    if (t.uv[0] >= 0 && spec.uses_uv()) {
      p.uv = static_cast<std::uint32_t>(geometry_.uvs.size());
      for (int k = 0; k < 3; ++k) geometry_.uvs.push_back(mesh.uvs[t.uv[k]]);
    }
    if (t.n[0] >= 0) {
      p.type = ShapeType::SmoothTriangle;
      p.extra = static_cast<std::uint32_t>(geometry_.normals.size());
      for (int k = 0; k < 3; ++k) {
        const Vec3 n = xf.normal(mesh.normals[t.n[k]]);
        geometry_.normals.push_back(length(n) > 0 ? normalize(n) : n);
      }
    } else {
      p.type = ShapeType::Triangle;
    }
    if (in.invert) p.flags |= kInverse;
    if (out) {
      out->push_back(p);
    } else {
      primitives_.push_back(p);
    }
  }
  if (in.in_csg && !group.children.empty()) add_csg_node(std::move(group), in, into);
}

void World::add_leaf(const ObjectNode& o, const Transform& xf, const Inherited& in,
                     std::vector<Primitive>* into) {
  Primitive p;
  p.flags = in.flags & ~kInverse;
  p.texture = with_inside(texture_for(*in.texture, in.texture_world), in);
  p.interior = static_cast<std::uint32_t>(in.interior);
  if (!leaf_shape(o, xf, p)) return;
  if (in.invert) p.flags |= kInverse;
  if (into) {
    into->push_back(p);
  } else if (primitive_bounds(p, geometry_).is_finite()) {
    primitives_.push_back(p);
  } else {
    unbounded_.push_back(p);
  }
}

bool World::leaf_shape(const ObjectNode& o, const Transform& xf, Primitive& p) {
  // Shapes that cannot fold the transform into their parameters keep it.
  auto keep_transform = [&] {
    if (xf.is_identity()) return;
    geometry_.transforms.push_back(xf);
    p.transform = static_cast<std::int32_t>(geometry_.transforms.size() - 1);
  };
  // Shapes whose data the geometry holds in a list (shared by the copies of a declared one).
  auto shared_shape = [&](ShapeType type, auto& list, const auto& data) {
    p.type = type;
    p.extra = static_cast<std::uint32_t>(list.size());
    list.push_back(data);
    keep_transform();
    return true;
  };
  switch (o.kind) {
    case ObjectNode::Kind::Sphere: {
      double s = 1;
      // A uv-mapped sphere keeps its transform: its uv turn with it.
      bool uv = false;
      for (const TextureRecord* t = &textures_[p.texture]; t && !uv; t = below(*t))
        uv = t->uv || t->normal_uv || t->entries_uv;
      if (!uv && is_similarity(xf.fwd, s)) {
        p.type = ShapeType::Sphere;
        p.a = xf.point(o.a);
        p.radius = o.radius * s;
      } else {
        p.type = ShapeType::TransformedSphere;
        p.a = o.a;
        p.radius = o.radius;
        keep_transform();
      }
      return true;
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
      return true;
    }
    case ObjectNode::Kind::Triangle:
    case ObjectNode::Kind::SmoothTriangle: {
      p.type =
          o.kind == ObjectNode::Kind::Triangle ? ShapeType::Triangle : ShapeType::SmoothTriangle;
      p.a = xf.point(o.a);
      p.b = xf.point(o.b);
      p.c = xf.point(o.c);
      if (length(cross(p.b - p.a, p.c - p.a)) == 0) return false;  // degenerate: dropped
      if (p.type == ShapeType::SmoothTriangle) {
        p.extra = static_cast<std::uint32_t>(geometry_.normals.size());
        for (Vec3 n : {o.na, o.nb, o.nc}) {
          const Vec3 w = xf.normal(n);
          geometry_.normals.push_back(length(w) > 0 ? normalize(w) : Vec3(1, 0, 0));
        }
      }
      return true;
    }
    case ObjectNode::Kind::Plane:
      p.type = ShapeType::Plane;
      p.a = normalize(xf.normal(o.a));
      p.radius = dot(p.a, xf.point(o.a * o.radius));
      return true;
    case ObjectNode::Kind::Cylinder:
    case ObjectNode::Kind::Cone:
    case ObjectNode::Kind::Disc:
    case ObjectNode::Kind::Torus:
      p.type = o.kind == ObjectNode::Kind::Cylinder ? ShapeType::Cylinder
               : o.kind == ObjectNode::Kind::Cone   ? ShapeType::Cone
               : o.kind == ObjectNode::Kind::Disc   ? ShapeType::Disc
                                                    : ShapeType::Torus;
      p.a = o.a;
      p.b = o.b;
      p.radius = o.radius;
      p.radius2 = o.radius2;
      if (o.open) p.flags |= kOpen;
      keep_transform();
      return true;
    case ObjectNode::Kind::Poly:
      return shared_shape(ShapeType::Poly, geometry_.polys, o.poly);
    case ObjectNode::Kind::Prism:
      return shared_shape(ShapeType::Prism, geometry_.prisms, o.prism);
    case ObjectNode::Kind::Lathe:
      return shared_shape(ShapeType::Lathe, geometry_.lathes, o.lathe);
    case ObjectNode::Kind::Sor:
      return shared_shape(ShapeType::Sor, geometry_.sors, o.sor);
    case ObjectNode::Kind::Blob:
      return shared_shape(ShapeType::Blob, geometry_.blobs, o.blob);
    case ObjectNode::Kind::HeightField:
      return shared_shape(ShapeType::HeightField, geometry_.height_fields, o.height_field);
    case ObjectNode::Kind::Polygon:
      if (!o.polygon) return false;  // degenerate: dropped
      return shared_shape(ShapeType::Polygon, geometry_.polygons, o.polygon);
    case ObjectNode::Kind::Isosurface:
      return shared_shape(ShapeType::Isosurface, geometry_.isosurfaces, o.isosurface);
    case ObjectNode::Kind::JuliaFractal:
      return shared_shape(ShapeType::JuliaFractal, geometry_.julia_fractals, o.julia_fractal);
    case ObjectNode::Kind::Superellipsoid:
      p.type = ShapeType::Superellipsoid;
      p.radius = o.radius;
      p.radius2 = o.radius2;
      keep_transform();
      return true;
    case ObjectNode::Kind::Glyph:
      if (o.glyph->edges.empty()) return false;  // a space
      p.type = ShapeType::Glyph;
      p.extra = static_cast<std::uint32_t>(geometry_.glyphs.size());
      p.radius = o.radius;  // the depth
      geometry_.glyphs.push_back(o.glyph);
      keep_transform();
      return true;
    default:
      return false;
  }
}

bool World::intersect(const Ray& ray, double tmin, double tmax, Hit& hit, std::uint8_t skip) const {
  double best = tmax;
  const Primitive* found = nullptr;
  // The infinite planes first, as POV-Ray tests them (its bounding tree queues them ahead of
  // every box): a bounded surface in the same plane, met at the same t, leaves the plane seen.
  for (const Primitive& p : unbounded_) {
    if (p.flags & skip) continue;
    const Primitive* leaf = nullptr;
    const double t = builtin::intersect(p, geometry_, ray, tmin, best, &leaf);
    if (t < best) {
      best = t;
      found = leaf;
    }
  }
  TriangleCrossing crossing;
  const Primitive* mesh_hit = nullptr;  // with that crossing
  if (!meshes_.empty()) {
    const std::int64_t i = meshes_.nearest(ray, tmin, best, skip, 0, crossing);
    if (i >= 0) found = mesh_hit = &primitives_[meshes_from_ + static_cast<std::size_t>(i)];
  }
  bvh_.traverse(ray, best, [&](std::uint32_t i, double& limit) {
    if (bvh_.flags(i) & skip) return false;
    const Primitive* leaf = nullptr;
    const double t = bvh_.intersect(i, primitives_[i], geometry_, ray, tmin, limit, &leaf);
    if (t < limit) {
      limit = t;
      found = leaf;
    }
    return false;
  });
  if (!found) return false;
  hit = found == mesh_hit ? make_hit(*found, geometry_, best, triangle_point(*found, crossing))
                          : make_hit(*found, geometry_, ray, best);
  return true;
}

Hit make_hit(const Primitive& leaf, const Geometry& g, const Ray& r, double t) {
  return make_hit(leaf, g, t, surface_point(leaf, g, r, t));
}

Hit make_hit(const Primitive& leaf, const Geometry& g, double t, const SurfacePoint& sp) {
  Hit hit;
  hit.t = t;
  hit.primitive = &leaf;
  hit.point = sp.point;
  hit.error = sp.error;
  hit.normal = surface_normal(leaf, g, hit.point);
  hit.geometric_normal = hit.normal;
  if (leaf.type == ShapeType::SmoothTriangle) {
    // Winding and vertex normals need not agree: keep it on the shading normal's side.
    const Vec3 ng = geometric_normal(leaf, g, hit.point);
    hit.geometric_normal = dot(ng, hit.normal) < 0 ? -ng : ng;
  }
  return hit;
}

bool World::stops_light(const Primitive& leaf, bool refractors_block) const {
  const TextureRecord& t = textures_[leaf.texture];
  // A rough refractor passes light by its lobes only (paths through it sample the lights).
  const bool refracts = interiors_[leaf.interior].ior != 1;
  return t.opaque || (refracts && (refractors_block || microfacet_alpha(t.finish) > 0));
}

Color World::visibility(Vec3 from, Vec3 to, bool refractors_block, const Primitive* leaving) const {
  const Vec3 d = to - from;
  const double length_to = length(d);
  const Ray ray{from, d / length_to, leaving};
  // Stop short of the target by the rounding of reaching it along the ray (the unit
  // direction, t, and o + d t: a few roundings of |to| and the distance), so a surface that
  // passes through the target itself does not shadow it.
  const double dist = length_to - rounding_gamma(6) * (length_to + max_abs(to));
  // Where every surface stops the light (opaque, or refracting while refractors block it),
  // any hit ends it: the first one the tree gives will do.
  if (opaque_shadows_ || (refractors_block && refractive_shadows_)) {
    if (!meshes_.empty() && meshes_.any(ray, 0, dist, 0)) return Color(0);
    bool blocked = false;
    double limit = dist;
    bvh_.traverse_any(ray, limit, [&](std::uint32_t i, double& tmax) {
      blocked = bvh_.intersect(i, primitives_[i], geometry_, ray, 0, tmax) < tmax;
      return blocked;
    });
    if (blocked) return Color(0);
    for (const Primitive& p : unbounded_) {
      if (builtin::intersect(p, geometry_, ray, 0, dist) < dist) return Color(0);
    }
    return Color(1);
  }
  // Walk through the surfaces between the two points, attenuating at each; one that stops
  // the light ends the walk before its hit record is made.
  Color through(1);
  auto stops = [&](const Primitive& leaf) {
    if (!stops_light(leaf, refractors_block)) return false;
    through = Color(0);
    return true;
  };
  shadow_hits(
      ray, 0, dist, 0,
      [&](const ShadowCrossing& x) {
        const TextureRecord& t = textures_[x.leaf().texture];
        // A texture of one colour (solid: neither layered nor patterned) needs no point, and
        // so no hit record, for its pigment.
        const RGBFT c = pigment_at(x.leaf(), t.solid ? Vec3() : x.hit().point);
        const Color rgb = linear(c.rgb);
        const double f = std::clamp(c.filter, 0.0, 1.0);
        const double tr = std::clamp(c.transmit, 0.0, 1.0 - f);
        through *= (rgb * f + Color(tr)) * (Color(1) - clamp01(t.finish.reflection));
        return !through.is_black();
      },
      stops);
  return through;
}

// POV-Ray's fog along a ray segment of length `depth` from ray.o (ray.d unit): each fog lets
// through exp(-depth x density / distance) of what lies behind (never less than its colour's
// transmit, tinted by its filter) and adds its colour for the rest. Ground fog's density is 1
// below fog_offset and 1 / (1 + h^2) at h fog_alts above it, integrated along the segment;
// turbulence thins a fog by up to turb_depth, less with distance.
Color World::fogged(const Ray& ray, double depth, Color colour, bool shadow) const {
  Color through(1), added(0);
  for (const FogSpec& f : fogs_) {
    double width = depth, density = 1;
    const Vec3 p1 = ray.o, p2 = ray.o + ray.d * width;
    if (f.type == 2) {
      const double start = (dot(p1, f.up) - f.offset) / f.alt;
      const double end = (dot(p2, f.up) - f.offset) / f.alt;
      if (start <= 0) {
        density = end <= 0 ? 1 : (std::atan(end) - start) / (end - start);
      } else if (end <= 0) {
        density = (std::atan(start) - end) / (start - end);
      } else {
        const double delta = start - end;
        density = std::abs(delta) > 1e-10 ? (std::atan(start) - std::atan(end)) / delta
                                          : 1 / (start * start + 1);
      }
    }
    if (f.turbulent) {
      const Vec3 mid = (p1 + p2) * 0.5;
      const Vec3 p(mid.x * f.turbulence.x, mid.y * f.turbulence.y, mid.z * f.turbulence.z);
      const double k = std::exp(-width / f.distance);
      width *=
          1 - k * std::min(1.0, turbulence_value(p, f.octaves, f.omega, f.lambda) * f.turb_depth);
    }
    const double att = std::max(std::exp(-width * density / f.distance), f.colour.transmit);
    through *= (Color(1 - f.colour.filter) + f.colour.rgb * f.colour.filter) * att;
    if (!shadow) added += f.colour.rgb * (1 - att);
  }
  return added + through * colour;
}

Color World::escape_radiance(Vec3 d) const { return sky_ ? linear(sky_raw(d)) : background_; }

Color World::sky_raw(Vec3 d) const {
  // POV-Ray 3.7: sky_sphere pigments are layers (the last written is the outermost), then the
  // background as one more layer; filter and transmit let the layers behind show through.
  Color col(0), fil(1);
  if (sky_) {
    for (std::size_t i = sky_->pigments.size(); i-- > 0;) {
      const Pigment& p = sky_->pigments[i];
      const RGBFT c = evaluate_pigment(p, sky_to_pattern_[i].point(d), color_space_);
      const double att = 1 - c.filter - c.transmit;
      col += c.rgb * fil * sky_->emission * att;
      fil *= c.rgb * c.filter + Color(c.transmit);
    }
  }
  col += background_raw_.rgb * fil;  // the background's own filter/transmit only matter for alpha
  return col;
}

}  // namespace dispatcher::builtin
