// Small helpers shared by the parser's source files (parser.cpp, expressions.cpp,
// scene_syntax.cpp). Not part of the parser's interface.
#pragma once

#include "adapters/builtin/sdl/parser.h"

#include <string>

namespace dispatcher::builtin::parser_internal {

constexpr double kEpsilon = 1e-10;  // POV-Ray's tolerance for = and for truth

inline Numeric make_float(double v) {
  Numeric n;
  n.c[0] = v;
  return n;
}

inline Numeric make_vector(double a, double b, double c) {
  Numeric n;
  n.c = {a, b, c, 0, 0};
  n.size = 3;
  return n;
}

inline const char* kind_name(Value::Kind k) {
  switch (k) {
    case Value::Kind::Numeric:
      return "a number, vector or colour";
    case Value::Kind::String:
      return "a string";
    case Value::Kind::Object:
      return "an object";
    case Value::Kind::Pigment:
      return "a pigment";
    case Value::Kind::Finish:
      return "a finish";
    case Value::Kind::Texture:
      return "a texture";
    case Value::Kind::Interior:
      return "an interior";
    case Value::Kind::Camera:
      return "a camera";
    case Value::Kind::Macro:
      return "a macro";
    case Value::Kind::Transform:
      return "a transform";
    case Value::Kind::ColorMap:
      return "a color_map";
    case Value::Kind::SkySphere:
      return "a sky_sphere";
    case Value::Kind::Normal:
      return "a normal";
    case Value::Kind::Array:
      return "an array";
    case Value::Kind::Material:
      return "a material";
    case Value::Kind::File:
      return "a file handle";
    case Value::Kind::Function:
      return "a function";
    case Value::Kind::Media:
      return "a media";
    case Value::Kind::Density:
      return "a density";
    case Value::Kind::Unsupported:
      return "a declaration outside the subset";
  }
  return "a value";
}

inline bool is_color_keyword(const std::string& w) {
  return w == "color" || w == "colour" || w == "rgb" || w == "rgbf" || w == "rgbt" ||
         w == "rgbft" || w == "srgb" || w == "srgbf" || w == "srgbt" || w == "srgbft" ||
         w == "red" || w == "green" || w == "blue" || w == "filter" || w == "transmit";
}

inline bool is_function(const std::string& w) {
  static const char* const names[] = {
      "strlen",       "val",       "asc",     "strcmp",     "abs",
      "acos",         "asin",      "atan",    "atan2",      "ceil",
      "cos",          "degrees",   "div",     "exp",        "floor",
      "int",          "ln",        "log",     "max",        "min",
      "mod",          "pow",       "radians", "select",     "sin",
      "sqrt",         "tan",       "vcross",  "vdot",       "vlength",
      "vnormalize",   "vrotate",   "defined", "sqr",        "sinh",
      "cosh",         "tanh",      "asinh",   "acosh",      "atanh",
      "vaxis_rotate", "seed",      "rand",    "dimensions", "dimension_size",
      "min_extent",   "max_extent"};
  if (w == "trace") return true;  // trace_syntax.cpp
  for (const char* n : names)
    if (w == n) return true;
  return false;
}

// A float as an int, clamped to [lo, hi] (NaN: lo): casting one out of range is undefined.
// The component a name after '.' selects (x/u/red 0, y/v/green 1, z/blue 2, t/filter 3,
// transmit 4), or -1.
inline int component_index(const Token& m) {
  if (m.is("x") || m.is("u") || m.is("red")) return 0;
  if (m.is("y") || m.is("v") || m.is("green")) return 1;
  if (m.is("z") || m.is("blue")) return 2;
  if (m.is("t") || m.is("filter")) return 3;
  if (m.is("transmit")) return 4;
  return -1;
}

inline int clamp_to_int(double v, int lo, int hi) {
  return v >= lo ? (v <= hi ? static_cast<int>(v) : hi) : lo;
}

// The nodes of a value's tree (shapes, CSG nodes, patterns and their pigments) and its depth.
// A declaration that copies earlier ones could otherwise double it each time.
struct TreeSize {
  long long nodes = 0;
  long long objects = 0;  // shapes and CSG nodes among them
  int depth = 0;
};
TreeSize tree_size(const Pigment& p);
// A file's whole contents; false when it cannot be opened.
bool read_text(const std::filesystem::path& p, std::string& out);
TreeSize tree_size(const Texture& t);
TreeSize tree_size(const ObjectNode& o);
TreeSize tree_size(const Value& v);

// Words the subset understands somewhere; elsewhere they are misplaced, not unsupported.
inline constexpr const char* kSubsetKeywords[] = {"adaptive",
                                                  "looks_like",
                                                  "normal_map",
                                                  "slope_map",
                                                  "brick",
                                                  "brick_size",
                                                  "control0",
                                                  "control1",
                                                  "hexagon",
                                                  "julia",
                                                  "mandel",
                                                  "mortar",
                                                  "quilted",
                                                  "texture_map",
                                                  "adc_bailout",
                                                  "agate",
                                                  "agate_turb",
                                                  "blob",
                                                  "julia_fractal",
                                                  "bicubic_patch",
                                                  "flatness",
                                                  "u_steps",
                                                  "v_steps",
                                                  "type",
                                                  "quaternion",
                                                  "hypercomplex",
                                                  "max_iteration",
                                                  "precision",
                                                  "slice",
                                                  "reciprocal",
                                                  "pwr",
                                                  "cube",
                                                  "boxed",
                                                  "bozo",
                                                  "bump_size",
                                                  "bumps",
                                                  "crackle",
                                                  "cubic_wave",
                                                  "cylindrical",
                                                  "dents",
                                                  "form",
                                                  "frequency",
                                                  "granite",
                                                  "lambda",
                                                  "leopard",
                                                  "marble",
                                                  "metric",
                                                  "normal",
                                                  "octaves",
                                                  "omnimax",
                                                  "omega",
                                                  "onion",
                                                  "panoramic",
                                                  "phase",
                                                  "planar",
                                                  "pigment_map",
                                                  "poly_wave",
                                                  "radial",
                                                  "ramp_wave",
                                                  "ripples",
                                                  "scallop_wave",
                                                  "sine_wave",
                                                  "spherical",
                                                  "spiral1",
                                                  "spotted",
                                                  "triangle_wave",
                                                  "turbulence",
                                                  "warp",
                                                  "waves",
                                                  "wood",
                                                  "wrinkles",
                                                  "albedo",
                                                  "ambient",
                                                  "ambient_light",
                                                  "angle",
                                                  "aperture",
                                                  "area_light",
                                                  "assumed_gamma",
                                                  "background",
                                                  "blue",
                                                  "blur_samples",
                                                  "box",
                                                  "brilliance",
                                                  "camera",
                                                  "caustics",
                                                  "checker",
                                                  "circular",
                                                  "color",
                                                  "color_map",
                                                  "colour",
                                                  "colour_map",
                                                  "cone",
                                                  "component",
                                                  "conserve_energy",
                                                  "crand",
                                                  "cubic",
                                                  "distance",
                                                  "cylinder",
                                                  "difference",
                                                  "diffuse",
                                                  "direction",
                                                  "disc",
                                                  "double_illuminate",
                                                  "emission",
                                                  "exponent",
                                                  "face_indices",
                                                  "fade_distance",
                                                  "fade_power",
                                                  "falloff",
                                                  "filter",
                                                  "finish",
                                                  "fisheye",
                                                  "focal_point",
                                                  "fog",
                                                  "fog_alt",
                                                  "fog_offset",
                                                  "fog_type",
                                                  "fresnel",
                                                  "global_settings",
                                                  "gradient",
                                                  "height_field",
                                                  "hierarchy",
                                                  "green",
                                                  "hollow",
                                                  "image_map",
                                                  "inside_vector",
                                                  "interior",
                                                  "interpolate",
                                                  "intersection",
                                                  "inverse",
                                                  "ior",
                                                  "jitter",
                                                  "light_source",
                                                  "location",
                                                  "look_at",
                                                  "map_type",
                                                  "matrix",
                                                  "max_trace_level",
                                                  "merge",
                                                  "mesh",
                                                  "mesh2",
                                                  "metallic",
                                                  "no_image",
                                                  "no_radiosity",
                                                  "no_reflection",
                                                  "no_shadow",
                                                  "normal_indices",
                                                  "normal_vectors",
                                                  "object",
                                                  "once",
                                                  "open",
                                                  "orient",
                                                  "orthographic",
                                                  "perspective",
                                                  "phong",
                                                  "phong_size",
                                                  "pigment",
                                                  "plane",
                                                  "png",
                                                  "poly",
                                                  "polygon",
                                                  "point_at",
                                                  "quadric",
                                                  "quartic",
                                                  "radius",
                                                  "red",
                                                  "reflection",
                                                  "reflection_exponent",
                                                  "rgb",
                                                  "rgbf",
                                                  "rgbft",
                                                  "rgbt",
                                                  "right",
                                                  "rotate",
                                                  "roughness",
                                                  "scale",
                                                  "shadowless",
                                                  "sky",
                                                  "sky_sphere",
                                                  "smooth",
                                                  "smooth_triangle",
                                                  "specular",
                                                  "sphere",
                                                  "spotlight",
                                                  "srgb",
                                                  "srgbf",
                                                  "srgbft",
                                                  "srgbt",
                                                  "strength",
                                                  "sturm",
                                                  "text",
                                                  "threshold",
                                                  "texture",
                                                  "texture_list",
                                                  "tightness",
                                                  "torus",
                                                  "transform",
                                                  "translate",
                                                  "transmit",
                                                  "triangle",
                                                  "ttf",
                                                  "turb_depth",
                                                  "ultra_wide_angle",
                                                  "union",
                                                  "up",
                                                  "uv_indices",
                                                  "uv_mapping",
                                                  "uv_vectors",
                                                  "vertex_vectors",
                                                  "water_level",
                                                  "isosurface",
                                                  "function",
                                                  "contained_by",
                                                  "max_gradient",
                                                  "max_trace",
                                                  "all_intersections",
                                                  "internal",
                                                  "pattern",
                                                  "sum",
                                                  "prod",
                                                  "media",
                                                  "absorption",
                                                  "scattering",
                                                  "eccentricity",
                                                  "extinction",
                                                  "density",
                                                  "density_map",
                                                  "method",
                                                  "intervals",
                                                  "samples",
                                                  "confidence",
                                                  "variance",
                                                  "ratio",
                                                  "aa_threshold",
                                                  "aa_level",
                                                  "media_interaction",
                                                  "media_attenuation"};

// A triangle whose corners are (nearly) in a line has no area: POV-Ray drops it.
bool degenerate(Vec3 a, Vec3 b, Vec3 c);

inline bool is_subset_keyword(const std::string& w) {
  for (const char* s : kSubsetKeywords)
    if (w == s) return true;
  return false;
}

}  // namespace dispatcher::builtin::parser_internal
