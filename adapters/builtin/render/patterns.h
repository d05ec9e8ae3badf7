// Pigment evaluation: uniform colours and the patterns of the subset (checker, gradient with
// a color_map, planar image_map), with POV-Ray's formulas, so that a pattern's edges and
// colours land where POV-Ray puts them.
#pragma once

#include "adapters/builtin/sdl/scene.h"

#include <functional>
#include <utility>
#include <vector>

namespace dispatcher::builtin {

// How colours read from image files become scene colours: POV-Ray 3.7 decodes them to linear
// and then to the scene's working space (assumed_gamma); with gamma handling off it uses the
// file's values as they are.
struct ColorSpace {
  bool gamma_correction = true;
  double assumed_gamma = 1;
};

// The pigment at point `p` given in the pigment's own pattern space (its `transform` already
// undone). Checker entries have their own transforms, relative to this space.
RGBFT evaluate_pigment(const Pigment& pigment, Vec3 p, const ColorSpace& space);

// Where an image_map's (or bump_map's) pattern-space point p falls on its image, by its
// map_type (POV-Ray's mappings): continuous pixel coordinates, x from the left, y from the
// top row. False where the image is not there (outside a `once` image, at a mapping's centre).
bool image_place(const Pigment& image_map, Vec3 p, double& xc, double& yc);

// Which of a list pattern's pigments (checker, brick, hexagon) shows at p in pattern space.
std::size_t list_index(const Pigment& pattern, Vec3 p);

// The entries of a map (color_map, pigment_map, texture_map) around v: the index of the first
// entry at or above v (the first or the last when v is outside; of entries at the last value,
// the last), and the weight of that entry against the one before.
template <class Entry>
std::pair<std::size_t, double> map_place(const std::vector<Entry>& map, double v) {
  if (v <= map.front().value) return {0, 1};
  if (v >= map.back().value) return {map.size() - 1, 1};
  for (std::size_t i = 1; i < map.size(); ++i) {
    if (v <= map[i].value) {
      const double span = map[i].value - map[i - 1].value;
      return {i, span <= 0 ? 1 : (v - map[i - 1].value) / span};
    }
  }
  return {map.size() - 1, 1};
}

// The value in [0, 1] of a valued pattern (gradient, bozo, marble, ...) at p in pattern
// space: turbulence, frequency, phase and wave applied, what its map is read at.
double pattern_value(const Pigment& pattern, Vec3 p);

// POV-Ray's scalar turbulence: noise values in [0, 1] summed over the octaves, each lambda
// times finer and omega times weaker (our own noise, not POV-Ray's tables).
double turbulence_value(Vec3 p, int octaves, double omega, double lambda);

// The normal `n` (unit, world space) at `point` tilted by a `normal { }`; `space` maps the
// normal's pattern space to world space.
Vec3 perturbed_normal(const Normal& normal, const Transform& space, Vec3 point, Vec3 n);
// The same for a pattern read at to_pattern(p) for world points p around `point` (a uv-mapped
// normal: through the surface's uv coordinates); the normal is tilted in world space.
Vec3 perturbed_normal_along(const Normal& normal, const std::function<Vec3(Vec3)>& to_pattern,
                            Vec3 point, Vec3 n);

// True when no point of the pigment can be filtering or transmitting (POV-Ray's opaque flag:
// shadow rays stop at such objects).
bool pigment_is_opaque(const Pigment& pigment);

// The first part of a pigment or normal whose values come from noise or from random points
// (bozo, granite, crackle, ripples, turbulence, f_noise3d, ...): its name, or nullptr. These
// are our own noise, not POV-Ray's tables, so they look alike but are not the same image.
const char* own_noise_in(const Pigment& pigment);
const char* own_noise_in(const Normal& normal);
const char* own_noise_in(const Function& function);

}  // namespace dispatcher::builtin
