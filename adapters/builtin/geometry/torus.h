// The torus about the y axis (major radius R, minor radius r): its quartic, solved by
// bracketing every root between the critical points of the polynomial, which never misses
// a crossing that changes sign (only exact tangents, which have no area); each root is then
// polished on the torus' distance function, which is better conditioned than the quartic.
#pragma once

#include "adapters/builtin/geometry/vecmath.h"

namespace dispatcher::builtin {

// Roots t of the ray o + t d (object space, any direction length) on the torus; returns how
// many (<= 4), unsorted.
int torus_roots(double major, double minor, Vec3 o, Vec3 d, double t[4]);

// Unnormalised outward normal at a point on the torus.
Vec3 torus_normal(double major, double minor, Vec3 p);

}  // namespace dispatcher::builtin
