// What a parsed scene file says, in POV-Ray's own terms (pigment, finish, camera vectors).
// The parser produces it; world.cpp turns it into the flat arrays the tracer reads.
#pragma once

#include <optional>
#include <vector>

#include "adapters/builtin/tokenizer.h"
#include "adapters/builtin/vecmath.h"

namespace dispatcher::builtin {

// A uniform colour pigment: rgb plus POV-Ray's filter (tinted transmission) and transmit
// (untinted transmission). The default pigment is black.
struct Pigment {
  Color rgb;
  double filter = 0, transmit = 0;
};

// POV-Ray's defaults.
struct Finish {
  Color ambient{0.1};
  double diffuse = 0.6;
  double phong = 0, phong_size = 40;
  Color reflection{0};
  Color emission{0};
};

struct Texture {
  Pigment pigment;
  Finish finish;
};

struct Interior {
  double ior = 1;
};

struct ObjectNode {
  enum class Kind { Sphere, Plane, Box, Triangle, Union };
  Kind kind = Kind::Sphere;
  SourceLocation loc;
  // sphere: a = centre, radius; plane: a = normal (unit), radius = distance along it;
  // box: a, b = corners; triangle: a, b, c.
  Vec3 a, b, c;
  double radius = 0;
  std::vector<ObjectNode> children;  // union
  Transform transform;               // object -> world, in the order the modifiers came
  std::optional<Texture> texture;    // unset: inherited from the enclosing union, or default
  std::optional<Interior> interior;
  bool no_shadow = false;
};

struct CameraSpec {
  Vec3 location{0, 0, 0}, direction{0, 0, 1}, up{0, 1, 0}, right{1.33, 0, 0}, sky{0, 1, 0};
  std::optional<Vec3> look_at;
  std::optional<double> angle;  // horizontal field of view, degrees
  double aperture = 0;
  std::optional<Vec3> focal_point;
  int blur_samples = 0;  // accepted; the job's spp decides how many lens samples there are
  Transform transform;
  SourceLocation loc;  // of the camera statement, for errors found when it is set up
};

struct LightSpec {
  Vec3 position;
  Color color{1};
  double fade_distance = 0, fade_power = 0;  // POV-Ray's attenuation, off unless both > 0
  bool shadowless = false;
};

struct GlobalSettings {
  std::optional<double> assumed_gamma;
  std::optional<int> max_trace_level;
  Color ambient_light{1};
};

struct Scene {
  CameraSpec camera;
  std::vector<LightSpec> lights;
  std::vector<ObjectNode> objects;
  Color background{0};
  GlobalSettings globals;
};

}  // namespace dispatcher::builtin
