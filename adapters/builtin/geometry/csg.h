// Constructive solid geometry as POV-Ray evaluates it: a node lists the crossings of its
// children along the ray and keeps those that lie on its surface. Union keeps all;
// intersection keeps a child's crossing where every other child contains the point; merge
// keeps it where no other child does. Difference is built as an intersection with the later
// children inverse (world.cpp), so these three are all there is.
#pragma once

#include "adapters/builtin/geometry/shapes.h"

namespace dispatcher::builtin {

// Nearest surface crossing of the node in (tmin, tmax), or kInfinity; `leaf` receives the
// leaf primitive that was crossed.
double csg_intersect(const CsgNode& node, const Geometry& g, const Ray& r, double tmin, double tmax,
                     const Primitive** leaf);

bool csg_inside(const CsgNode& node, const Geometry& g, Vec3 point);

}  // namespace dispatcher::builtin
