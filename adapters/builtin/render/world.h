// The render-ready form of a Scene: flat primitive arrays in BVH order (CSG nodes as single
// primitives), textures in world space, lights, camera, sky. Built once per frame; read-only
// while rendering, so any number of threads may trace in it. Both models read it: the path
// tracer (integrator.h) through materials, POV-Ray's classic model (classic.h) through
// textures and finishes.
#pragma once

#include "adapters/builtin/geometry/bvh.h"
#include "adapters/builtin/geometry/embree_triangles.h"
#include "adapters/builtin/geometry/shapes.h"
#include "adapters/builtin/render/camera.h"
#include "adapters/builtin/render/media.h"
#include "adapters/builtin/render/patterns.h"
#include "adapters/builtin/sdl/scene.h"

#include <map>
#include <set>
#include <string>
#include <vector>

namespace dispatcher::builtin {

// The world-space bounds of an object's primitives as the engine builds them (infinite
// coordinates for an unbounded one; empty for one with no surface): min_extent, max_extent.
Bounds object_bounds(const ObjectNode& object);

// How the path model lets a POV-Ray texture scatter light (SUBSET.md, "Materials", explains
// the mapping). diffuse + mirror + transmission <= 1 per channel, so no path gains energy.
struct Material {
  Color emission;  // pigment * (ambient * ambient_light + emission), times opacity
  Color diffuse;   // Lambertian reflectance
  Color phong;     // highlight weight; the highlight has the light's colour
  double phong_size = 40;
  Color specular;  // Blinn highlight weight (POV-Ray's `specular`)
  double specular_exponent = 20;
  Color mirror;        // perfect specular reflection
  Color transmission;  // light passing the surface: refracted when ior != 1
  double ior = 1;
  // A rough surface (SUBSET.md, "Rough surfaces"): alpha > 0 is the GGX roughness of the
  // mirror lobe, then a rough reflection with Schlick's Fresnel from `mirror` (its value at
  // normal incidence), and of the transmission lobe, then a rough dielectric when ior != 1.
  // The diffuse lobe lies under the reflection and gets what its Fresnel leaves.
  double alpha = 0;
  bool coat = false;  // the mirror's f0 comes from the ior (a `fresnel` reflection)
  // Probabilities of continuing a path by the diffuse, mirror, transmission lobe.
  double p_diffuse = 0, p_mirror = 0, p_transmission = 0;
  bool has_direct() const {
    return !diffuse.is_black() || !phong.is_black() || !specular.is_black() || alpha > 0;
  }
};

// The GGX alpha of a finish read as a rough surface, 0 for any other: a `reflection { }`
// with `metallic` (a conductor) or `fresnel` (a dielectric) and a `specular` highlight, whose
// `roughness` r (POV-Ray's Blinn exponent n = 1/r) gives the alpha of the Beckmann lobe
// that this exponent approximates, n = 2 / alpha^2 - 2 (Walter et al. 2007):
// alpha = sqrt(2 r / (1 + 2 r)), below 1.
double microfacet_alpha(const Finish& f);
// The lobes' probabilities in proportion to their mean weights.
void set_lobe_probabilities(Material& m);

// A texture placed in the world: its pigment evaluated in pattern space.
struct TextureRecord {
  Pigment pigment;
  Matrix34 to_pattern;  // world point -> the pigment's pattern space
  Finish finish;
  bool solid = true;             // a uniform colour: evaluating it needs no point
  bool opaque = true;            // POV-Ray's opaque flag: no filter or transmit anywhere
  std::optional<Normal> normal;  // a `normal { }` that tilts the shading normal
  Transform normal_space;        // the normal's pattern space -> world (uv: -> uv space)
  bool uv = false;               // the pigment is read at the surface's uv (uv_mapping)
  bool normal_uv = false;        // and the normal
  std::int32_t below = -1;       // a layered texture's next layer down (-1: none)
  std::int32_t inside = -1;      // the interior_texture seen from inside (-1: this one)
  // A patterned texture: `pigment` is its pattern, and these its entries (each the top of
  // its own texture); the list patterns pick one by index, the others blend two by value.
  struct Entry {
    double value = 0;
    std::uint32_t texture = 0;
  };
  std::vector<Entry> map;
  bool entries_uv = false;  // some entry (or theirs) is uv-mapped
};

// The textures a patterned texture shows at a point, with their weights (1 or 2 of them; an
// `average` all of its entries).
struct TextureBlend {
  const TextureRecord* texture[kMaxAverageEntries] = {};
  double weight[kMaxAverageEntries] = {};
  int count = 0;
};

struct InteriorRecord {
  double ior = 1;
  double caustics = 0;
  double fade_distance = 0, fade_power = 0;
  Color fade_colour{0};
  bool hollow = false;  // fog and media are seen inside
  std::vector<MediaRecord> media;
  // POV-Ray's attenuation of light that travelled `d` inside (1: no fading).
  Color fade(double d, bool shadow) const;
};

struct Light {
  Vec3 position;
  Color color;  // linear (path model)
  Color raw;    // as written in the scene (classic model: POV-Ray's working space)
  double fade_distance = 0, fade_power = 0;
  bool shadowless = false;
  bool spotlight = false;
  bool parallel = false;    // every ray along `direction`, from the plane through the position
  Vec3 direction{0, 0, 1};  // spotlight, parallel: towards point_at
  double cos_radius = 1, cos_falloff = 1, tightness = 0;
  bool area = false;
  Vec3 axis1, axis2;
  int size1 = 1, size2 = 1, adaptive = 100;
  bool jitter = false, circular = false, orient = false;
  bool area_illumination = false;  // each point of the area aims and attenuates its own light
  bool media_interaction = true, media_attenuation = false;
  // POV-Ray's Attenuate_Light: spotlight cone (to_light is the unit vector from the lit point
  // to the light) times distance fading. (Inline: most lights have neither, and every shadow
  // ray of the path model asks.)
  double attenuation(Vec3 to_light, double d) const {
    return spotlight || fade_power > 0 ? shaped_attenuation(to_light, d) : 1;
  }
  double shaped_attenuation(Vec3 to_light, double d) const;
  // The unit vector from `point` towards the light, and the distance to it (a parallel
  // light's: to the plane through its position across its rays, negative beyond it).
  Vec3 toward(Vec3 point, double& dist) const;
  // Where a shadow ray from `point` ends: the position, or the point on that plane (the
  // point itself beyond it, where nothing shadows).
  Vec3 shadow_target(Vec3 point) const;
  // A point of the light for one shadow ray or photon of the path model: uniform over an
  // area light's rectangle (its disc when circular), u, v in [0, 1); a point light's position.
  Vec3 point(double u, double v) const;
};

struct Hit {
  double t = 0;
  const Primitive* primitive = nullptr;  // the leaf that was hit
  Vec3 point, normal;     // normal: outward (for inverse leaves too), unit length, smoothed
  Vec3 error;             // the exact hit lies within point +- error (shapes.h, SurfacePoint)
  Vec3 geometric_normal;  // unsmoothed, on the same side as normal
};

// The hit record of ray r meeting `leaf` at t: the point refined onto the surface with its
// error bound, and the normals. World::intersect and shadow_hits fill their hits with it.
Hit make_hit(const Primitive& leaf, const Geometry& g, const Ray& r, double t);
// The same from the point found already (triangle_point of the tracer's crossing).
Hit make_hit(const Primitive& leaf, const Geometry& g, double t, const SurfacePoint& sp);

// A surface a shadow ray crosses (World::shadow_hits): its leaf and ray parameter, and its
// hit record, made when first asked for (a walk through filters of one colour needs none).
class ShadowCrossing {
public:
  ShadowCrossing(const Primitive& leaf, double t, const Geometry& g, const Ray& ray,
                 const TriangleCrossing* crossing)
      : leaf_(leaf), t_(t), geometry_(g), ray_(ray), crossing_(crossing) {}
  const Primitive& leaf() const { return leaf_; }
  const Hit& hit() const {
    if (!made_) {
      hit_ = crossing_ ? make_hit(leaf_, geometry_, t_, triangle_point(leaf_, *crossing_))
                       : make_hit(leaf_, geometry_, ray_, t_);
      made_ = true;
    }
    return hit_;
  }

private:
  const Primitive& leaf_;
  double t_;
  const Geometry& geometry_;
  const Ray& ray_;
  const TriangleCrossing* crossing_;  // a mesh triangle's, from the tracer
  mutable Hit hit_;
  mutable bool made_ = false;
};

// pbrt-v4's OffsetRayOrigin: p moved along the geometric normal n to w's side by the extent
// of its error box along n, then each moved coordinate one more double away from the
// surface, so that the offset itself cannot round back into the error box.
inline Vec3 offset_ray_origin(Vec3 p, Vec3 error, Vec3 n, Vec3 w) {
  const double d = dot(vabs(n), error);
  const Vec3 offset = dot(w, n) < 0 ? n * -d : n * d;
  auto away = [](double p, double off) {
    const double o = p + off;
    return off > 0 ? next_double_up(o) : off < 0 ? next_double_down(o) : o;
  };
  return {away(p.x, offset.x), away(p.y, offset.y), away(p.z, offset.z)};
}

// The origin of a ray leaving the surface at `hit` in direction w: the hit point moved off
// the surface, to w's side of it, far enough that the new ray cannot hit the same surface
// again. Every ray spawned from a surface (bounces, shadow rays, photons) starts here.
inline Vec3 spawn_origin(const Hit& hit, Vec3 w) {
  return offset_ray_origin(hit.point, hit.error, hit.geometric_normal, w);
}

// The triangle that a ray from spawn_origin(hit, side) in direction d cannot meet again: the
// hit's, when d goes away from its plane on that side (a plane is crossed once, and the
// origin lies off it on that side), else none.
inline const Primitive* left_behind(const Hit& hit, Vec3 side, Vec3 d) {
  if (hit.primitive == nullptr || (hit.primitive->type != ShapeType::Triangle &&
                                   hit.primitive->type != ShapeType::SmoothTriangle)) {
    return nullptr;
  }
  const double a = dot(side, hit.geometric_normal), b = dot(d, hit.geometric_normal);
  return (a > 0 && b > 0) || (a < 0 && b < 0) ? hit.primitive : nullptr;
}

// A ray leaving the surface at `hit` in direction d, starting on side's side of it.
inline Ray spawn_ray(const Hit& hit, Vec3 side, Vec3 d) {
  return {spawn_origin(hit, side), d, left_behind(hit, side, d)};
}

// Who traces a scene's top-level triangles: Embree when there are many of them and this
// Embree can (embree_triangles.h), or always the engine's own BVH (for tests and benchmarks
// that compare the two).
enum class MeshTracing { Auto, OwnBvh };

class World {
public:
  // Throws dispatcher::Error (degenerate camera).
  World(const Scene& scene, int width, int height, MeshTracing tracing = MeshTracing::Auto);

  // What building the world of `scene` takes, counted before it is built (the engine's memory
  // limit): its primitives (two copies while the BVH orders them) with their bounds, smooth
  // normals and transforms; and the BVH.
  struct Bytes {
    std::uint64_t geometry = 0, bvh = 0;
  };
  static Bytes bytes_for(const Scene& scene);

  // Nearest hit in (tmin, tmax); primitives with any of `skip` flags are passed over
  // (kNoImage for camera rays, kNoReflection for reflected rays).
  bool intersect(const Ray& ray, double tmin, double tmax, Hit& hit, std::uint8_t skip = 0) const;
  bool intersect(const Ray& ray, double tmax, Hit& hit) const {
    return intersect(ray, 0, tmax, hit);
  }
  // The hits of primitives that cast shadows in (tmin, tmax), nearest first, each at least
  // `gap` beyond the one before (POV-Ray moves its shadow ray to each hit and ignores what is
  // nearer than its tolerance); `on_hit(const ShadowCrossing&)` returns false to stop.
  // `stops(leaf)` may end the walk at a surface before its hit record is made, even at one
  // the tree meets before the nearest (an opaque surface stops the light wherever it lies on
  // the segment).
  template <class F, class Stops>
  void shadow_hits(const Ray& ray, double tmin, double tmax, double gap, F&& on_hit,
                   Stops&& stops) const;
  template <class F>
  void shadow_hits(const Ray& ray, double tmin, double tmax, double gap, F&& on_hit) const {
    shadow_hits(ray, tmin, tmax, gap, on_hit, [](const Primitive&) { return false; });
  }

  // Fraction of a light's power that reaches `from` (already offset off its surface) from
  // `to` in the path model: 0 or 1 for opaque occluders; filter/transmit surfaces let light
  // through, tinted, without refraction (POV-Ray's shadows); no_shadow objects are skipped.
  // With `refractors_block` surfaces of ior != 1 stop the light too: a photon map carries
  // what passes them (as caustics), and it must not arrive twice. `leaving`: the ray's
  // (Ray::leaving), from left_behind().
  Color visibility(Vec3 from, Vec3 to, bool refractors_block = false,
                   const Primitive* leaving = nullptr) const;
  // Whether a surface on `leaf` stops a shadow ray of visibility() instead of tinting it:
  // opaque, or refracting where refractors block (or rough, whose light paths sample).
  bool stops_light(const Primitive& leaf, bool refractors_block) const;

  const Camera& camera() const { return camera_; }
  const std::vector<Light>& lights() const { return lights_; }
  const Geometry& geometry() const { return geometry_; }
  const TextureRecord& texture(const Primitive& p) const { return textures_[p.texture]; }
  // The texture a ray sees at a hit on p: its interior_texture when it meets the surface
  // from inside (its outward normal along the ray) and p has one.
  const TextureRecord& texture_seen(const Primitive& p, bool from_inside) const {
    const TextureRecord& t = textures_[p.texture];
    return from_inside && t.inside >= 0 ? textures_[t.inside] : t;
  }
  const InteriorRecord& interior(const Primitive& p) const { return interiors_[p.interior]; }
  double ior(std::uint32_t interior) const { return interiors_[interior].ior; }
  const InteriorRecord& interior(std::uint32_t interior) const { return interiors_[interior]; }
  // A layered texture's next layer down, or null.
  const TextureRecord* below(const TextureRecord& t) const {
    return t.below < 0 ? nullptr : &textures_[static_cast<std::size_t>(t.below)];
  }
  // A patterned texture's entries at a world point of `leaf`.
  TextureBlend blend_of(const TextureRecord& t, const Primitive& leaf, Vec3 point) const;
  // The pigment of one layer at a world point of `leaf`, in the scene's own colour values.
  RGBFT pigment_of(const TextureRecord& t, const Primitive& leaf, Vec3 point) const;
  // The pigment of a leaf at a world point; of a layered texture, the layers seen through each
  // other as one colour (its filtering as plain transmission), for the path model.
  RGBFT pigment_at(const Primitive& p, Vec3 point) const;
  RGBFT stack_pigment(const TextureRecord& top, const Primitive& p, Vec3 point) const;
  // The shading normal at a hit on `leaf`: `n` (unit, either side) tilted by the layer's
  // `normal { }`.
  Vec3 shading_normal(const TextureRecord& t, const Primitive& leaf, Vec3 point, Vec3 n) const;
  // The uv coordinates (u, v, 0) of a point on a leaf: interpolated over a mesh triangle,
  // POV-Ray's longitude and latitude on a sphere; (0, 0) on shapes without any.
  Vec3 uv_at(const Primitive& leaf, Vec3 point) const;
  // The path model's material at a hit (colours linear).
  Material material_at(const Primitive& p, Vec3 point) const;
  Material material_of(const TextureRecord& t, const Primitive& p, Vec3 point) const;
  const Material& material(const Primitive& p) const { return materials_[p.texture]; }
  // Background radiance in the path model (linear).
  Color background() const { return background_; }
  // What an escaping ray brings back in the path model: the sky_sphere (linear) or background.
  Color escape_radiance(Vec3 d) const;
  // What a ray escaping in direction d sees in the classic model (sky_sphere over background).
  Color sky_raw(Vec3 d) const;
  // Classic model: `colour`, seen at `depth` along `ray`, through the scene's fogs (a shadow
  // ray's light only dimmed by them).
  bool has_fog() const { return !fogs_.empty(); }
  // Classic model: whether any media exist (in an interior or the atmosphere), and the
  // atmosphere's media.
  bool has_media() const { return has_media_; }
  const std::vector<const MediaRecord*>& atmosphere() const { return atmosphere_refs_; }
  Color fogged(const Ray& ray, double depth, Color colour, bool shadow = false) const;
  bool has_sky_sphere() const { return sky_.has_value(); }
  Color linear(Color c) const;  // scene colour -> linear, as the path model reads it

  int max_trace_level() const { return max_trace_level_; }  // 0: not set by the scene
  double adc_bailout() const { return adc_bailout_; }
  // The size of the scene: the largest side of the box around the bounded objects and the
  // camera (1 when there is nothing bounded). The classic model scales POV-Ray's fixed
  // tolerances by it for scenes smaller than a unit.
  double extent() const { return extent_; }
  Color ambient_light() const { return ambient_light_; }
  Color irid_wavelength() const { return irid_wavelength_; }
  const ColorSpace& color_space() const { return color_space_; }
  bool legacy_opacity() const { return legacy_; }  // scenes before 3.7: POV-Ray 3.6's opacity
  bool gamma_correction() const { return gamma_correction_; }
  // Classic model: traced values in the working space -> linear light for the film.
  Color output_linear(Color working) const;
  const std::vector<std::string>& features() const { return features_; }
  // The noise patterns the scene's surfaces show (own_noise_in: our noise, not POV-Ray's).
  const std::set<std::string>& own_noise() const { return own_noise_; }
  std::size_t primitive_count() const { return primitives_.size() + unbounded_.size(); }
  // Whether Embree traces the top-level triangles (embree_triangles.h).
  bool embree_traces_triangles() const { return !meshes_.empty(); }
  // The top-level primitives: bounded ones in BVH order (then those Embree traces), then
  // planes and unbounded CSG.
  const std::vector<Primitive>& bounded_primitives() const { return primitives_; }
  const std::vector<Primitive>& unbounded_primitives() const { return unbounded_; }
  // Interiors of the objects the camera is inside (classic refraction starts from them).
  const std::vector<std::uint32_t>& camera_interiors() const { return camera_interiors_; }

private:
  struct Inherited;
  // A scene object as primitives, into `into` (a CSG node's children) or, when it is null,
  // into the BVH's list or the unbounded one.
  void add_object(const ObjectNode& o, const Transform& parent, const Inherited& in,
                  std::vector<Primitive>* into);
  Inherited inherit(const ObjectNode& o, const Transform& parent, const Inherited& from);
  void add_csg(const ObjectNode& o, const Transform& xf, const Inherited& in,
               std::vector<Primitive>* into);
  // One primitive for a node whose children are in it: bounds from them, the node stored.
  void add_csg_node(CsgNode node, const Inherited& in, std::vector<Primitive>* into);
  // o seen only inside its clipped_by objects, or (bounds) along rays that meet its bounds.
  void add_limited(const ObjectNode& o, const Transform& xf, const Inherited& in,
                   std::vector<Primitive>* into, bool bounds);
  void add_mesh(const MeshData& mesh, const Transform& xf, const Inherited& in,
                std::vector<Primitive>* into);
  void add_leaf(const ObjectNode& o, const Transform& xf, const Inherited& in,
                std::vector<Primitive>* into);
  // The shape of a leaf in world space; false when there is none (a degenerate triangle).
  bool leaf_shape(const ObjectNode& o, const Transform& xf, Primitive& p);
  std::uint32_t texture_for(const Texture& texture, const Transform& world_pigment);
  std::uint32_t layer_for(const Texture& texture, const Transform& world_pigment);
  // The leaf's texture record, given the interior_texture it inherits (if any).
  std::uint32_t with_inside(std::uint32_t record, const Inherited& in);
  // place: where the interior's media were given (its object's parent frame -> world).
  std::uint32_t interior_for(const Interior* interior, bool hollow, const Transform& place);
  Material make_material(const RGBFT& pigment, const Finish& finish,
                         const InteriorRecord& in) const;

  Camera camera_;
  std::vector<Light> lights_;
  std::vector<TextureRecord> textures_;
  std::vector<Material> materials_;  // per texture, for solid pigments
  std::vector<InteriorRecord> interiors_;
  std::map<std::pair<const Interior*, bool>, std::uint32_t> interior_index_;
  std::vector<Primitive> primitives_;  // bounded: in BVH leaf order, then meshes_' triangles
  std::vector<Primitive> unbounded_;   // planes and unbounded CSG: tested one by one
  Geometry geometry_;
  BVH bvh_;
  EmbreeTriangles meshes_;  // over primitives_ from meshes_from_ on, if any
  std::size_t meshes_from_ = 0;
  Color background_;
  RGBFT background_raw_;
  std::optional<SkySphere> sky_;
  std::vector<FogSpec> fogs_;
  std::vector<MediaRecord> atmosphere_;
  std::vector<const MediaRecord*> atmosphere_refs_;
  bool has_media_ = false;
  std::vector<Matrix34> sky_to_pattern_;
  double gamma_ = 1;
  bool gamma_correction_ = true;
  bool legacy_ = false;
  ColorSpace color_space_;
  Color ambient_light_{1};
  Color irid_wavelength_{0.25, 0.18, 0.14};
  int max_trace_level_ = 0;
  double adc_bailout_ = 1.0 / 255;
  double extent_ = 1;
  bool has_normals_ = false;    // some texture has a normal { }
  bool opaque_shadows_ = true;  // no filter/transmit/no_shadow: any hit blocks the light
  // Every surface casts shadows and stops_light(leaf, true): any hit blocks the light where
  // refractors block it (visibility's refractors_block).
  bool refractive_shadows_ = true;
  std::vector<std::uint32_t> camera_interiors_;
  std::vector<std::string> features_;
  std::set<std::string> own_noise_;
  void note_own_noise(const TextureRecord& t);
};

// One object on its own, for the parser's trace(): the nearest hit of a ray with it, in the
// space the object was declared in.
class ObjectTracer {
public:
  explicit ObjectTracer(const ObjectNode& object);
  // The nearest hit along origin + t * direction (t > 0) and the outward unit normal there;
  // false on a miss (or a zero direction).
  bool trace(Vec3 origin, Vec3 direction, Vec3& point, Vec3& normal) const;

private:
  World world_;
};

template <class F, class Stops>
void World::shadow_hits(const Ray& ray, double tmin, double tmax, double gap, F&& on_hit,
                        Stops&& stops) const {
  // Successive nearest hits: a shadow ray rarely crosses more than a few surfaces.
  double from = tmin;
  for (int crossings = 0; crossings < 256; ++crossings) {
    double best = tmax;
    const Primitive* found = nullptr;
    const Primitive* leaf = nullptr;
    // Keeps `p` when it casts a shadow and is hit nearer than `limit`.
    auto consider = [&](const Primitive& p, double& limit) {
      if (!p.casts_shadow()) return;
      const Primitive* l = nullptr;
      const double t = builtin::intersect(p, geometry_, ray, from, limit, &l);
      if (t < limit) {
        limit = t;
        found = &p;
        leaf = l;
      }
    };
    TriangleCrossing crossing;
    const Primitive* mesh_hit = nullptr;  // with that crossing
    if (!meshes_.empty()) {
      const std::int64_t i = meshes_.nearest(ray, from, best, 0, kCastsShadow, crossing);
      if (i >= 0)
        found = leaf = mesh_hit = &primitives_[meshes_from_ + static_cast<std::size_t>(i)];
    }
    // A surface that stops the light ends the walk wherever it lies on the segment: the
    // traversal need not look for anything nearer.
    bool stopped = false;
    bvh_.traverse(ray, best, [&](std::uint32_t i, double& limit) {
      if (!(bvh_.flags(i) & kCastsShadow)) return false;
      const Primitive* l = nullptr;
      const double t = bvh_.intersect(i, primitives_[i], geometry_, ray, from, limit, &l);
      if (t < limit) {
        limit = t;
        found = &primitives_[i];
        leaf = l;
        stopped = stops(*l);
      }
      return stopped;
    });
    if (stopped) return;
    for (const Primitive& p : unbounded_) consider(p, best);
    if (!found || stops(*leaf)) return;
    if (!on_hit(
            ShadowCrossing(*leaf, best, geometry_, ray, leaf == mesh_hit ? &crossing : nullptr)))
      return;
    from = best + gap;
  }
}

}  // namespace dispatcher::builtin
