// POV-Ray's polygon: one or more closed outlines in a plane, each closed by repeating its first
// point, the inside of all of them by the even-odd rule (so an outline within another is a
// hole). The shape lives in its own plane space, z = 0 (the Primitive's transform places it);
// a ray meets the plane at one t, kept when that point is inside (POV-Ray's crossing test).
// A flat surface without an inside, like a triangle.
#pragma once

#include "adapters/builtin/geometry/spline_curve.h"
#include "adapters/builtin/geometry/vecmath.h"

#include <vector>

namespace dispatcher::builtin {

struct PolygonShape {
  std::vector<Point2> points;  // in the plane, each outline closed by its first point again
  Point2 lo, hi;               // bounds in the plane

  // From POV-Ray's points (3D, closed outlines already repeated): the plane's frame (plane
  // space -> the polygon's space) and the points in it. False when the points are collinear
  // or not in one plane (POV-Ray ignores such polygons).
  static bool from_points(const std::vector<Vec3>& points, PolygonShape& out, Transform& frame);
  bool contains(double u, double v) const;  // POV-Ray's in_polygon
};

// The crossing of o + t d (plane space, any direction length) with the polygon; returns how
// many (0 or 1).
int polygon_roots(const PolygonShape& s, Vec3 o, Vec3 d, double* t);

}  // namespace dispatcher::builtin
