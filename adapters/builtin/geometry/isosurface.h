// POV-Ray's isosurface: the points of its container (a box or a sphere) where a function
// equals the threshold, solid where it is less. A ray's crossings are found within the
// container's chord by POV-Ray's method: an interval is searched only where max_gradient
// allows the function to reach the threshold (its values at the ends, less max_gradient
// times the length, over two), halving it down to `accuracy`; a change of sign found there
// is then bisected to full precision. A function steeper than max_gradient says may so be
// missed where POV-Ray misses it too. The container's surface is seen where the function
// is below the threshold on it, unless `open`.
#pragma once

#include "adapters/builtin/geometry/function.h"
#include "adapters/builtin/geometry/vecmath.h"

#include <memory>

namespace dispatcher::builtin {

struct IsosurfaceShape {
  std::shared_ptr<const Function> function;
  bool sphere = false;               // the container: a sphere (centre, radius) or a box
  Vec3 lo{-1, -1, -1}, hi{1, 1, 1};  // box
  Vec3 centre{0, 0, 0};
  double radius = 1;
  double threshold = 0, accuracy = 0.001, max_gradient = 1.1;
  bool open = false;
  int max_trace = 1;  // crossings reported along a ray (all_intersections: as many as fit)
  double value(Vec3 q) const { return (*function)(q)-threshold; }
};

// The crossings in (tmin, tmax) of o + t d (any direction length), ascending, at most
// min(max, max_trace).
int isosurface_roots(const IsosurfaceShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t,
                     int max);
bool isosurface_inside(const IsosurfaceShape& s, Vec3 q);
// The outward normal (not unit length) at q: the container's where q is on it and inside the
// solid, else the function's gradient; and a bound on q's distance to that surface.
Vec3 isosurface_normal(const IsosurfaceShape& s, Vec3 q, double* distance);
void isosurface_box(const IsosurfaceShape& s, Vec3& lo, Vec3& hi);

}  // namespace dispatcher::builtin
