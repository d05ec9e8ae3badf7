// POV-Ray's height_field, in its grid space: vertex (x, z) of an nx by nz grid is at
// (x, height, z) with heights from 0 to 65535 (POV-Ray's 16-bit values; the object's
// transform scales the grid to the unit square and 65536 to 1). Each cell is two triangles
// split along the diagonal from (x + 1, z) to (x, z + 1), as POV-Ray splits it. Rays are
// traced through the cells the ray's x-z projection crosses (a 2D DDA), each cell skipped
// where the ray's height range misses its vertices', each triangle crossed with the
// watertight test (shapes.h); where the ray passes a cell corner both neighbouring cells are
// tested too, so no ray slips between cells. Crossings below the water level (the bottom
// of POV-Ray's bounding box) are dropped, which leaves the surface open there; the inside
// is below the surface (and below the water level) within the grid.
#pragma once

#include "adapters/builtin/geometry/vecmath.h"

#include <cstdint>
#include <vector>

namespace dispatcher::builtin {

struct HeightFieldShape {
  int nx = 0, nz = 0;           // vertices across x and z (at least 2 each)
  std::vector<double> heights;  // row by row from z = 0, nx per row
  double bottom = 0, top = 0;   // the bounding box in y: the water level or the lowest
                                // height less 0.001, the highest plus 0.001 (POV-Ray's)
  bool smooth = false;
  // smooth: POV-Ray's vertex normals, the mean of the four triangles' around each vertex
  // held as it holds them (each component times 32767, truncated to an integer).
  std::vector<Vec3> normals;
  // The lowest and highest height of each cell (nx - 1 by nz - 1).
  std::vector<float> cell_lo, cell_hi;

  // From the heights (nx * nz of them, row 0 at z = 0) and the water level (0..1).
  static HeightFieldShape build(int nx, int nz, std::vector<double> heights, double water_level,
                                bool smooth);
  double at(int x, int z) const {
    return heights[static_cast<std::size_t>(z) * static_cast<std::size_t>(nx) +
                   static_cast<std::size_t>(x)];
  }
};

// The crossings in (tmin, tmax) of o + t d (grid space, any direction length), ascending, at
// most `max` (the nearest).
int height_field_roots(const HeightFieldShape& s, Vec3 o, Vec3 d, double tmin, double tmax,
                       double* t, int max);

// POV-Ray's inside test: within the grid's x-z extent, below the top of the box and below
// the triangle above the point (heights raised to the water level), or below the water.
bool height_field_inside(const HeightFieldShape& s, Vec3 q);

// The triangle's normal at q (upwards, not unit length), as POV-Ray's flat normal.
Vec3 height_field_normal(const HeightFieldShape& s, Vec3 q);

// The cell under q (clamped to the grid) and q's position in it (fx, fz in [0, 1]).
void height_field_cell(const HeightFieldShape& s, Vec3 q, int& x, int& z, double& fx, double& fz);

}  // namespace dispatcher::builtin
