// POV-Ray's swept and revolved solids, each in its own space:
//  - prism: a closed spline curve in the x-z plane swept along y from height1 to height2,
//    straight (linear_sweep) or towards the origin (conic_sweep: the curve scaled by y);
//  - lathe: a spline curve in the (radius, y) plane turned about the y axis;
//  - sor: a surface of revolution whose radius squared is a cubic in y between each pair of
//    its points;
//  - superellipsoid: (|x|^(2/e) + |y|^(2/e))^(e/n) + |z|^(2/n) = 1 within the unit cube.
// A ray's crossings are found analytically where the shape allows it: for the prism, the
// roots in s of the curve segments meeting the plane the ray sweeps, and the two caps; for
// the lathe, the polynomial in s (twice the segment's degree) of the segment turned about
// the axis meeting the ray; for the sor, the cubic in t of each piece. The superellipsoid's
// crossings are bracketed along the ray's chord through the cube, by a golden-section search
// for its minimum when it is convex (e, n <= 2), otherwise by sampling between the planes
// where its function is not smooth (the coordinate planes), then bisected.
#pragma once

#include "adapters/builtin/geometry/spline_curve.h"
#include "adapters/builtin/geometry/vecmath.h"

#include <array>
#include <vector>

namespace dispatcher::builtin {

struct PrismShape {
  Curve curve;  // a point (u, v) of the curve is (u, y, v) (conic: (u y, y, v y))
  double height1 = 0, height2 = 1;  // height1 < height2
  bool conic = false, open = false;
};

struct LatheShape {
  Curve curve;  // (radius, y)
};

struct SorShape {
  // radius^2 = c[0] + c[1] u + c[2] u^2 + c[3] u^3 with u = y - y0, for y in [y0, y1].
  struct Piece {
    double y0 = 0, y1 = 0;
    std::array<double, 4> c{};
    double radius = 0;  // the largest radius of the piece
    double radius2_at(double y) const;
    double slope_at(double y) const;  // d radius^2 / dy
  };
  std::vector<Piece> pieces;  // ascending in y, each starting where the last ends
  double base_radius2 = 0, cap_radius2 = 0, radius = 0;
  bool open = false;
  // From POV-Ray's points (at least 4; x >= 0, y increasing from the second to the one but
  // last): the cubic through points i+1 and i+2 whose slopes there are those of the chords
  // from point i to i+2 and from i+1 to i+3.
  static SorShape from_points(const std::vector<Point2>& points, bool open);
  const Piece& piece_at(double y) const;
};

// Each returns the crossings in (tmin, tmax) of o + t d (any direction length), ascending,
// at most `max` (the nearest).
int prism_roots(const PrismShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t, int max);
int lathe_roots(const LatheShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t, int max);
int sor_roots(const SorShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t, int max);
int superellipsoid_roots(double e, double n, Vec3 o, Vec3 d, double tmin, double tmax, double* t,
                         int max);

bool prism_inside(const PrismShape& s, Vec3 q);
bool lathe_inside(const LatheShape& s, Vec3 q);
bool sor_inside(const SorShape& s, Vec3 q);
double superellipsoid_value(double e, double n, Vec3 q);  // < 0 inside

// The outward normal (not unit length) at q of the part of the surface nearest to it, and an
// upper bound on q's distance to the surface.
Vec3 prism_normal(const PrismShape& s, Vec3 q, double* distance);
Vec3 lathe_normal(const LatheShape& s, Vec3 q, double* distance);
Vec3 sor_normal(const SorShape& s, Vec3 q, double* distance);
Vec3 superellipsoid_normal(double e, double n, Vec3 q, double* distance);

// Their bounds in their own space.
void prism_box(const PrismShape& s, Vec3& lo, Vec3& hi);
void lathe_box(const LatheShape& s, Vec3& lo, Vec3& hi);
void sor_box(const SorShape& s, Vec3& lo, Vec3& hi);

}  // namespace dispatcher::builtin
