// Small helpers shared by the parser's source files (parser.cpp, expressions.cpp,
// scene_syntax.cpp). Not part of the parser's interface.
#pragma once

#include <string>

#include "adapters/builtin/parser.h"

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
    case Value::Kind::Numeric: return "a number, vector or colour";
    case Value::Kind::String: return "a string";
    case Value::Kind::Object: return "an object";
    case Value::Kind::Pigment: return "a pigment";
    case Value::Kind::Finish: return "a finish";
    case Value::Kind::Texture: return "a texture";
    case Value::Kind::Interior: return "an interior";
    case Value::Kind::Camera: return "a camera";
    case Value::Kind::Macro: return "a macro";
  }
  return "a value";
}

inline bool is_color_keyword(const std::string& w) {
  return w == "color" || w == "colour" || w == "rgb" || w == "rgbf" || w == "rgbt" ||
         w == "rgbft" || w == "red" || w == "green" || w == "blue" || w == "filter" ||
         w == "transmit";
}

inline bool is_function(const std::string& w) {
  static const char* const names[] = {
      "abs",  "acos",  "asin",    "atan",    "atan2", "ceil",   "cos",     "degrees",
      "div",  "exp",   "floor",   "int",     "ln",    "log",    "max",     "min",
      "mod",  "pow",   "radians", "select",  "sin",   "sqrt",   "tan",     "vcross",
      "vdot", "vlength", "vnormalize", "vrotate", "defined"};
  for (const char* n : names)
    if (w == n) return true;
  return false;
}

// Words the subset understands somewhere; elsewhere they are misplaced, not unsupported.
inline constexpr const char* kSubsetKeywords[] = {
    "ambient", "ambient_light", "angle", "aperture", "assumed_gamma", "background",
    "blur_samples", "box", "camera", "color", "colour", "conserve_energy", "diffuse",
    "direction", "emission", "fade_distance", "fade_power", "filter", "finish",
    "focal_point", "global_settings", "interior", "ior", "light_source", "location",
    "look_at", "max_trace_level", "no_shadow", "object", "perspective", "phong",
    "phong_size", "pigment", "plane", "reflection", "rgb", "rgbf", "rgbft", "rgbt", "right",
    "rotate", "scale", "shadowless", "sky", "sphere", "texture", "translate", "transmit",
    "triangle", "union", "up", "red", "green", "blue"};

inline bool is_subset_keyword(const std::string& w) {
  for (const char* s : kSubsetKeywords)
    if (w == s) return true;
  return false;
}

}  // namespace dispatcher::builtin::parser_internal
