#include "adapters/blender/blender_border.h"

namespace dispatcher::blender {

namespace {
// The pixel's centre rather than its edge: p / size in float32 can land a hair below p and
// truncate to p - 1; the centre is half a pixel from both neighbours.
float edge_for(int pixel, int size) {
  if (pixel <= 0) return 0.f;
  if (pixel >= size) return 1.f;
  return static_cast<float>((pixel + 0.5) / size);
}
}  // namespace

Border border_for(const Rect& rect, int width, int height) {
  Border b;
  b.min_x = edge_for(rect.x0, width);
  b.max_x = edge_for(rect.x1, width);
  b.min_y = edge_for(height - rect.y1, height);  // Blender counts rows from the bottom
  b.max_y = edge_for(height - rect.y0, height);
  return b;
}

int blender_pixel(float edge, int size) {
  // Blender: disprect.xmin = rd->border.xmin * winx; (float times int, stored to an int).
  return static_cast<int>(edge * static_cast<float>(size));
}

}  // namespace dispatcher::blender
