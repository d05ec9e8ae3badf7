// A glyph of POV-Ray's `text`: the outline of a TrueType character (its curves flattened into
// edges, in em units) in the x-y plane, extruded from z = 0 to z = depth. Inside where a
// horizontal ray from the point crosses the outline an odd number of times (TrueType's fonts
// are drawn so that this is their fill).
#pragma once

#include "adapters/builtin/geometry/vecmath.h"

#include <vector>

namespace dispatcher::builtin {

struct GlyphOutline {
  struct Edge {
    double x0, y0, x1, y1;
  };
  std::vector<Edge> edges;
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;  // of the edges
  void add(double x0, double y0, double x1, double y1);
  bool inside_2d(double x, double y) const;
};

// The crossings t in (tmin, tmax) of o + t d with the extruded glyph, ascending; at most
// `max` (the nearest). Returns how many.
int glyph_roots(const GlyphOutline& g, double depth, Vec3 o, Vec3 d, double tmin, double tmax,
                double* t, int max);
bool glyph_inside(const GlyphOutline& g, double depth, Vec3 q);
// The outward normal of the face nearest to q, and how far q is from it.
Vec3 glyph_normal(const GlyphOutline& g, double depth, Vec3 q, double* distance = nullptr);

}  // namespace dispatcher::builtin
