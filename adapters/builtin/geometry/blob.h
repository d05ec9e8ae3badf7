// POV-Ray's blob: the surface where a sum of component fields equals the threshold, inside
// where the sum is greater. A component of strength S and radius r adds
// S (1 - (d/r)^2)^2 where d < r: for a sphere d is the distance from its centre, for a
// cylinder the distance from its axis between the two end points and from the nearer end
// point beyond them (POV-Ray's cylinder, base hemisphere and apex hemisphere elements). Each
// element has its own space (the component's transforms): a sphere centred at the origin, a
// cylinder along z from 0 to its length.
//
// Along a ray each element's field is a quartic in t between the points where the ray
// enters and leaves it, so the sum is a piecewise quartic: its roots are found piece by
// piece, each bracketed between the critical points of the piece and bisected
// (polynomial_roots_between), as POV-Ray solves each interval.
#pragma once

#include "adapters/builtin/geometry/vecmath.h"

#include <cstdint>
#include <limits>
#include <vector>

namespace dispatcher::builtin {

struct BlobElement {
  enum class Kind : std::uint8_t { Sphere, Cylinder, BaseCap, ApexCap };
  Kind kind = Kind::Sphere;
  Transform space;    // element space -> blob space
  double length = 0;  // cylinder and its caps: the axis from z = 0 to z = length
  double radius2 = 1;
  // The field at squared distance s < radius2: (c4 s + c2) s + c0, which is
  // strength (1 - s / radius2)^2.
  double c4 = 0, c2 = 0, c0 = 0;
};

struct BlobShape {
  double threshold = 1;
  std::vector<BlobElement> elements;
  Vec3 lo{std::numeric_limits<double>::infinity()};  // bounds in blob space
  Vec3 hi{-std::numeric_limits<double>::infinity()};

  // A sphere component (centre, radius, strength) placed by `placement` (component space
  // -> blob space).
  void add_sphere(Vec3 centre, double radius, double strength, const Transform& placement);
  // A cylinder component from a to b (a != b) with its two end caps.
  void add_cylinder(Vec3 a, Vec3 b, double radius, double strength, const Transform& placement);

  double field(Vec3 q) const;   // the summed field at a point of blob space
  Vec3 gradient(Vec3 q) const;  // its gradient
};

// The crossings in (tmin, tmax) of o + t d (blob space, any direction length), ascending, at
// most `max` (the nearest).
int blob_roots(const BlobShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t, int max);

// Inside where the field exceeds the threshold (less POV-Ray's tolerance of 1e-6).
bool blob_inside(const BlobShape& s, Vec3 q);

// The outward normal (minus the field's gradient, not unit length) and a first-order bound
// on q's distance to the surface.
Vec3 blob_normal(const BlobShape& s, Vec3 q, double* distance);

}  // namespace dispatcher::builtin
