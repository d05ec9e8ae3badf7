// What a parsed scene file says, in POV-Ray's own terms (pigment, finish, camera vectors).
// The parser produces it; world.cpp turns it into the flat arrays the tracers read.
#pragma once

#include "adapters/builtin/geometry/blob.h"
#include "adapters/builtin/geometry/glyph.h"
#include "adapters/builtin/geometry/height_field.h"
#include "adapters/builtin/geometry/isosurface.h"
#include "adapters/builtin/geometry/julia_fractal.h"
#include "adapters/builtin/geometry/polygon.h"
#include "adapters/builtin/geometry/polynomial.h"
#include "adapters/builtin/geometry/swept.h"
#include "adapters/builtin/geometry/vecmath.h"
#include "adapters/builtin/sdl/tokenizer.h"

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace dispatcher::builtin {

// A colour with POV-Ray's filter (tinted transmission) and transmit (untinted transmission).
struct RGBFT {
  Color rgb;
  double filter = 0, transmit = 0;
};

struct ImageMap;  // patterns.h: decoded pixels of an image_map

struct Pigment;
// An entry of a color_map: at `value` the pattern shows `colour`.
struct ColorMapEntry {
  double value = 0;
  RGBFT colour;
};
// An entry of a pigment_map: at `value` the pattern shows that pigment.
struct PigmentMapEntry;

// POV-Ray's wave types: how a pattern's value (after frequency and phase) becomes the index
// into its map.
enum class Wave { Ramp, Triangle, Sine, Scallop, Cubic, Poly };

// A pigment: a uniform colour or one of the patterns of the subset. Patterns are evaluated in
// pattern space; `transform` maps pattern space to the space of the object it is attached to
// (the pigment's own transforms, then those of its texture and of the object that came after).
// The same description serves a `normal`'s pattern (Normal below).
struct Pigment {
  enum class Pattern {
    Solid,
    Checker,
    Gradient,
    ImageMap,
    // Patterns with a value in [0, 1], read through the color_map or pigment_map:
    Bozo,
    Granite,
    Marble,
    Wood,
    Agate,
    Wrinkles,
    Crackle,
    Leopard,
    Radial,
    Ripples,
    Waves,
    Onion,
    Spherical,
    Cylindrical,
    Planar,
    Boxed,
    Dents,
    Spiral1,
    Spiral2,
    Quilted,
    Average,  // the pigment_map's (texture_map's) entries weighed by their values
    Mandel,   // POV-Ray's fractal patterns: the iterations before escape, over the most
    Julia,
    Function,  // function { }: its value at the point, wrapped into [0, 1)
    // List patterns, like checker: which of their pigments (in `checker`) a point shows.
    Brick,
    Hexagon
  };
  Pattern pattern = Pattern::Solid;
  // Solid: the colour (the default pigment is black).
  Color rgb;
  double filter = 0, transmit = 0;
  // Checker, Brick, Hexagon: the two (three) pigments they alternate between (colours are
  // solid pigments); brick's first is the mortar.
  std::vector<Pigment> checker;
  Vec3 brick_size{8, 3, 4.5};
  double mortar = 0.5;
  // Quilted: the cubic's control points (POV-Ray's defaults, both 1).
  double control0 = 1, control1 = 1;
  // Mandel and Julia: the most iterations, the power of z, and Julia's constant.
  int max_iterations = 0;
  int fractal_exponent = 2;
  double julia_re = 0, julia_im = 0;
  // Gradient: the direction; the value is the fractional part of dot(p, gradient).
  Vec3 gradient{0, 1, 0};
  std::vector<ColorMapEntry> color_map;      // (empty: POV-Ray's grey ramp, or its own per pattern)
  std::vector<PigmentMapEntry> pigment_map;  // instead of color_map
  // Modifiers of the valued patterns: turbulence (a displacement of the point by vector
  // noise over `octaves`, each `lambda` times finer and `omega` times weaker), frequency and
  // phase, the wave, the crackle form, the agate turbulence, spiral arms.
  Vec3 turbulence{0, 0, 0};
  int octaves = 6;
  double omega = 0.5, lambda = 2;
  double frequency = 1, phase = 0;
  Wave wave = Wave::Ramp;
  double wave_exponent = 1;  // poly_wave
  double agate_turb = 1;
  Vec3 crackle_form{-1, 1, 0};
  double crackle_metric = 2, crackle_offset = 0;
  int spiral_arms = 1;
  int wave_sources = 10;                     // waves, ripples: global_settings { number_of_waves }
  std::shared_ptr<const Function> function;  // Function
  // ImageMap (and a normal's bump_map): the image is laid onto the pattern space by its
  // map_type, POV-Ray's: 0 planar (the unit square onto x, y), 1 spherical (about the origin),
  // 2 cylindrical (about y, one copy from y = 0 to 1), 5 torus (about y, major radius 1).
  std::shared_ptr<const ImageMap> image;
  int map_type = 0;
  bool once = false;
  int interpolate = 0;  // 0: nearest pixel; 2: bilinear; 4: normalised
  double image_filter_all = 0, image_transmit_all = 0;
  Transform transform;
  // uv_mapping: evaluated at the surface's (u, v, 0) through `transform` alone (the object's
  // placement does not move it).
  bool uv_mapping = false;
  bool is_solid() const { return pattern == Pattern::Solid; }
  // Patterns that pick one of the pigments in `checker` rather than read a map.
  bool is_list() const {
    return pattern == Pattern::Checker || pattern == Pattern::Brick || pattern == Pattern::Hexagon;
  }
};

struct PigmentMapEntry {
  double value = 0;
  Pigment pigment;
};

// A `normal { pattern [amount] ... }`: the surface normal tilted along the pattern's slope
// (its gradient in pattern space), `amount` the bump height (POV-Ray's bump_size).
struct NormalMapEntry;
struct Normal {
  Pigment pattern;  // the pattern, its modifiers and its transform; colours unused
  double amount = 0.5;
  double accuracy = 0.02;  // how far from the point the slope is sampled (POV-Ray's default)
  // normal_map { [v normal] ... }: the normals of the two entries around the pattern's value
  // blended (each entry in this one's pattern space, as a pigment_map's pigments are).
  std::vector<NormalMapEntry> normal_map;
  // slope_map { [v <height, slope>] ... }: the pattern's value read as a height, the Hermite
  // cubic through the entries' heights with their slopes; the normal tilts along its slope.
  struct SlopeEntry {
    double value = 0, height = 0, slope = 0;
  };
  std::vector<SlopeEntry> slope_map;
  // bump_map { }: the pattern is an ImageMap whose grey (or, with use_index, palette index:
  // `palette_indices`, row by row from the top) is the height, times `amount`.
  std::shared_ptr<const std::vector<int>> palette_indices;
};
struct NormalMapEntry {
  double value = 0;
  Normal normal;
};

// POV-Ray's defaults. reflection_min/max with falloff give variable reflection.
struct Finish {
  Color ambient{0.1};
  Color emission{0};
  double diffuse = 0.6, diffuse_back = 0;
  double brilliance = 1;
  double brilliance_adjust = 1;  // `diffuse albedo`: (brilliance + 1) / 2
  double phong = 0, phong_size = 40;
  double specular = 0, roughness = 0.05;
  double metallic = 0;  // tints highlights with the pigment
  Color reflection{0};  // the maximum (the only value of `reflection R`)
  Color reflection_min{0};
  double reflection_falloff = 1, reflection_exponent = 1;
  double reflect_metallic = 0;
  bool fresnel_reflection = false;
  bool conserve_energy = false;
  double crand = 0;  // graininess: each light's diffuse term less a random part of it
  // irid { amount [thickness T] [turbulence t] }: POV-Ray's thin-film interference, each
  // light's term and the reflection tinted by 1 + amount * cos(2 pi T (|n.l| + |n.v|) /
  // irid_wavelength) per channel (T varied by turbulence on our own noise).
  double irid = 0, irid_thickness = 0, irid_turbulence = 0;
};

// The most entries an `average` texture_map may have (a hit lights each of them).
constexpr std::size_t kMaxAverageEntries = 16;

// The most layers a layered texture may have (the classic model keeps one reflection per
// layer on the stack).
constexpr std::size_t kMaxTextureLayers = 16;

struct Texture;
// An entry of a texture_map: at `value` the pattern shows that texture.
struct TextureMapEntry;

struct Texture {
  Pigment pigment;  // of a patterned texture (`map` not empty): the pattern, colours unused
  Finish finish;
  std::optional<Normal> normal;
  // A layered texture: the layers under this one, the nearest first. POV-Ray puts the texture
  // written last on top; a lower layer shows where the ones above it filter or transmit.
  std::vector<Texture> under;
  // A patterned texture: `texture { checker texture { } texture { } }` (and brick, hexagon:
  // the entries by index) or `texture { pattern texture_map { [v texture] ... } }` (blended by
  // the pattern's value, as a pigment_map blends pigments). Its pigment is the pattern; its
  // finish and normal are unused, each entry has its own.
  std::vector<TextureMapEntry> map;
  bool patterned() const { return !map.empty(); }
  // Moves the texture's patterns (a transform of the texture or of its object). An object's
  // transforms leave uv-mapped patterns where they are: they are fixed to the surface.
  void transform_by(const Transform& t, bool by_object = false) {
    if (!(by_object && pigment.uv_mapping)) pigment.transform = t * pigment.transform;
    if (normal && !(by_object && normal->pattern.uv_mapping))
      normal->pattern.transform = t * normal->pattern.transform;
    for (Texture& layer : under) layer.transform_by(t, by_object);
    for_each_entry([&](Texture& e) { e.transform_by(t, by_object); });
  }
  template <class F>
  void for_each_entry(F&& f);
  template <class F>
  void for_each_entry(F&& f) const;
  // Whether any layer's pigment or normal is uv-mapped.
  bool uses_uv() const {
    if (pigment.uv_mapping || (normal && normal->pattern.uv_mapping)) return true;
    for (const Texture& layer : under)
      if (layer.uses_uv()) return true;
    bool uv = false;
    for_each_entry([&](const Texture& e) { uv = uv || e.uses_uv(); });
    return uv;
  }
  // texture { uv_mapping ... } and an object's uv_mapping: every layer's pigment and normal.
  void set_uv_mapping() {
    pigment.uv_mapping = true;
    if (normal) normal->pattern.uv_mapping = true;
    for (Texture& layer : under) layer.set_uv_mapping();
    for_each_entry([](Texture& e) { e.set_uv_mapping(); });
  }
};

struct TextureMapEntry {
  double value = 0;  // unused by the list patterns
  Texture texture;
};

template <class F>
void Texture::for_each_entry(F&& f) {
  for (TextureMapEntry& e : map) f(e.texture);
}
template <class F>
void Texture::for_each_entry(F&& f) const {
  for (const TextureMapEntry& e : map) f(e.texture);
}

// A `media { }`: POV-Ray 3.7's participating media, in an object's interior or the whole
// scene (the atmosphere). Its coefficients are per unit length, each times the density at the
// point: the product of its `density { }` patterns' colours (1 without any).
struct MediaSpec {
  Color absorption{0}, emission{0}, scattering{0};
  // 1 isotropic, 2 Mie hazy, 3 Mie murky, 4 Rayleigh, 5 Henyey-Greenstein (eccentricity).
  int scattering_type = 1;
  double eccentricity = 0;
  double extinction = 1;  // how much scattering also dims the light that passes
  std::vector<Pigment> density;
  // How the media is sampled along a ray (POV-Ray's defaults since 3.5).
  int method = 3, intervals = 1, min_samples = 10, max_samples = 10;
  double confidence = 0.9, variance = 1.0 / 128, ratio = 0.9, jitter = 0;
  double aa_threshold = 0.1;
  int aa_level = 3;
  void transform_by(const Transform& t) {
    for (Pigment& d : density) d.transform = t * d.transform;
  }
};

struct Interior {
  double ior = 1;
  double caustics = 0;  // POV-Ray's faked caustics in shadows of transparent objects
  // Light travelling inside fades with distance d: fade_colour + (1 - fade_colour) /
  // (1 + (d / fade_distance)^fade_power); off unless fade_distance != 0.
  double fade_distance = 0, fade_power = 0;
  Color fade_colour{0};
  std::vector<MediaSpec> media;  // seen only along rays inside hollow objects (POV-Ray's rule)
};

// Triangles of a mesh or mesh2, shared by every instance of a declared mesh.
struct MeshData {
  struct Triangle {
    int v[3] = {0, 0, 0};
    int n[3] = {-1, -1, -1};   // -1: flat (the face normal)
    int texture = -1;          // index into textures; -1: the mesh's own texture
    int uv[3] = {-1, -1, -1};  // into uvs; -1: (0, 0)
  };
  std::vector<Vec3> vertices, normals;
  std::vector<Vec3> uvs;  // (u, v, 0): uv_vectors
  std::vector<Triangle> triangles;
  std::vector<Texture> textures;
};

// material { texture { } interior { } }: both at once, for an object or a #declare.
struct MaterialSpec {
  std::optional<Texture> texture;
  std::optional<Interior> interior;
};

struct ObjectNode {
  enum class Kind {
    Sphere,
    Plane,
    Box,
    Triangle,
    SmoothTriangle,
    Cylinder,
    Cone,
    Disc,
    Torus,
    Poly,   // quadric, cubic, quartic, poly
    Glyph,  // one character of a `text`, which is a union of them
    Prism,
    Lathe,
    Sor,
    Superellipsoid,  // radius = e, radius2 = n
    Blob,
    HeightField,  // in its grid space (height_field.h); the transform scales it to 1
    Polygon,      // in its plane space (polygon.h); the transform places the plane
    Isosurface,
    JuliaFractal,
    Mesh,
    Union,
    Merge,
    Intersection,
    Difference
  };
  Kind kind = Kind::Sphere;
  SourceLocation loc;
  // sphere: a = centre, radius; plane: a = normal (unit), radius = distance along it;
  // box: a, b = corners; triangle: a, b, c (smooth_triangle: normals na, nb, nc);
  // cylinder: a = base, b = cap, radius; cone: a, radius = base, b, radius2 = cap;
  // disc: a = centre, b = normal (unit), radius, radius2 = hole radius;
  // torus: radius = major, radius2 = minor, about the y axis.
  Vec3 a, b, c, na, nb, nc;
  double radius = 0, radius2 = 0;
  bool open = false;  // cylinder, cone: no end caps
  std::shared_ptr<const MeshData> mesh;
  std::shared_ptr<const Polynomial> poly;
  std::shared_ptr<const GlyphOutline> glyph;  // extruded to z = radius
  std::shared_ptr<const PrismShape> prism;
  std::shared_ptr<const LatheShape> lathe;
  std::shared_ptr<const SorShape> sor;
  std::shared_ptr<const BlobShape> blob;
  std::shared_ptr<const HeightFieldShape> height_field;
  std::shared_ptr<const PolygonShape> polygon;  // null: degenerate (dropped, as POV-Ray does)
  std::shared_ptr<const IsosurfaceShape> isosurface;
  std::shared_ptr<const JuliaFractalShape> julia_fractal;
  std::vector<ObjectNode> children;  // union, merge, intersection, difference
  // Lights inside a CSG (and a declared light_source, a union of its looks_like shape): in
  // this node's frame, so that its transforms move them; the parser adds them to the scene's
  // lights where the node is placed (Scene::lights).
  std::vector<struct LightSpec> lights;
  // clipped_by: only where the point is inside every one of these is the object's surface
  // kept; their own surfaces are never seen (the object is left open). In the object's own
  // frame (so the object's later transforms move them too). bounded_by: kept only for
  // `clipped_by { bounded_by }` (a bound is otherwise a hint, and the BVH needs none).
  std::vector<ObjectNode> clipped_by, bounded_by;
  Transform transform;             // object -> parent, in the order the modifiers came
  std::optional<Texture> texture;  // unset: inherited from the enclosing CSG, or default
  // interior_texture: what a ray meeting the surface from inside sees (unset: the texture;
  // inherited from the enclosing CSG apart from the texture, as POV-Ray does).
  std::optional<Texture> interior_texture;
  std::optional<Interior> interior;
  bool no_shadow = false, no_image = false, no_reflection = false, no_radiosity = false;
  bool inverse = false;
  bool double_illuminate = false;
  std::optional<bool> hollow;  // unset: as the enclosing CSG (POV-Ray's default: not hollow)
  bool is_csg() const {
    return kind == Kind::Union || kind == Kind::Merge || kind == Kind::Intersection ||
           kind == Kind::Difference;
  }
};

struct CameraSpec {
  enum class Type {
    Perspective,
    Orthographic,
    Fisheye,
    UltraWideAngle,
    Omnimax,
    Panoramic,
    Cylinder1,  // cylinder 1 to 4: POV-Ray's four cylindrical projections
    Cylinder2,
    Cylinder3,
    Cylinder4,
    Spherical
  };
  Type type = Type::Perspective;
  std::optional<double> v_angle;               // spherical: the vertical field of view (angle H, V)
  bool up_given = false, right_given = false;  // an orthographic camera sizes itself otherwise
  Vec3 location{0, 0, 0}, direction{0, 0, 1}, up{0, 1, 0}, right{1.33, 0, 0}, sky{0, 1, 0};
  std::optional<Vec3> look_at;
  std::optional<double> angle;  // horizontal field of view, degrees
  double aperture = 0;
  std::optional<Vec3> focal_point;
  int blur_samples = 0;  // accepted; the job's spp decides how many lens samples there are
  Transform transform;
  // #version below 3.5: POV-Ray's old camera syntax takes each item where it is written (a
  // transform before look_at moves the location that look_at then aims from); the parser has
  // set the vectors as they end and the camera takes them as they are (angle only as the
  // field of view of the projections other than perspective).
  bool in_order = false;
  SourceLocation loc;  // of the camera statement, for errors found when it is set up
};

struct LightSpec {
  // The light moved by t (its position, aim and area axes).
  void transform_by(const Transform& t) {
    position = t.point(position);
    point_at = t.point(point_at);
    axis1 = t.vector(axis1);
    axis2 = t.vector(axis2);
  }
  Vec3 position;
  Color color{1};
  double fade_distance = 0, fade_power = 0;  // POV-Ray's attenuation, off unless power > 0
  bool shadowless = false;
  // spotlight: radius and falloff in degrees, tightness the exponent of cos
  bool spotlight = false;
  // parallel: the light's rays all run along point_at - position, from the plane through
  // the position across them.
  bool parallel = false;
  SourceLocation parallel_at;
  Vec3 point_at{0, 0, 1};
  double spot_radius = 30, spot_falloff = 45, tightness = 0;
  // area_light: axis1 x axis2 spanned by size1 x size2 lights
  bool area = false;
  Vec3 axis1{0, 0, 1}, axis2{0, 1, 0};
  int size1 = 0, size2 = 0;
  int adaptive = 100;  // POV-Ray's default: subdivide to the full grid
  bool jitter = false, circular = false, orient = false;
  // Each point of the area light aims and attenuates its own light (POV-Ray 3.7's
  // area_illumination), instead of the light's centre doing it for all.
  bool area_illumination = false;
  SourceLocation area_illumination_at;
  bool media_interaction = true;   // lights the scattering media
  bool media_attenuation = false;  // dimmed by the atmosphere's media and fog on its way
};

struct SkySphere {
  std::vector<Pigment> pigments;  // outermost last, as written
  Color emission{1};
  Transform transform;
};

// A `fog { }`: POV-Ray's constant fog (fog_type 1) or ground fog (2), which thins out above
// `fog_offset` over `fog_alt` along `up`; `turbulence` varies its density.
struct FogSpec {
  int type = 1;
  double distance = 0;
  RGBFT colour;  // filter tints what is seen through the fog; transmit is its least clarity
  double offset = 0, alt = 0;
  Vec3 up{0, 1, 0};
  bool turbulent = false;
  Vec3 turbulence{0, 0, 0};
  double turb_depth = 0.5;
  int octaves = 6;
  double omega = 0.5, lambda = 2;
};

struct GlobalSettings {
  std::optional<double> assumed_gamma;
  std::optional<int> max_trace_level;
  std::optional<double> adc_bailout;
  Color ambient_light{1};
  Color irid_wavelength{0.25, 0.18, 0.14};  // POV-Ray's default, for `irid`
  // Where a `radiosity { }` block asked for global illumination (the path model gives it).
  std::optional<SourceLocation> radiosity;
};

struct Scene {
  CameraSpec camera;
  std::vector<LightSpec> lights;
  std::vector<ObjectNode> objects;
  RGBFT background;
  std::optional<SkySphere> sky_sphere;
  std::vector<FogSpec> fogs;
  std::vector<MediaSpec> media;  // the atmosphere: seen outside objects and in hollow ones
  Texture default_texture;       // #default, for objects that have no texture
  GlobalSettings globals;
  double version = 3.7;                 // the #version in force at the end of the scene
  bool version_given = false;           // whether the scene said #version at all
  std::optional<SourceLocation> wrote;  // the first #write, whose output was discarded
  std::optional<SourceLocation> rand;   // the first rand() (our generator, not POV-Ray's)
  // POV-Ray 3.7 turns gamma handling off for scenes without assumed_gamma that are older
  // than 3.7 or say no #version: the traced values are then written to the file as they are.
  bool gamma_correction() const {
    return globals.assumed_gamma.has_value() || (version_given && version >= 3.7);
  }
};

}  // namespace dispatcher::builtin
