// Pixel rectangles as Blender's render border. Blender keeps the border as four float32
// fractions of the frame, origin at the bottom left, and turns each edge e into the pixel
// int(e * size) (truncation, in float). The fractions here hit the wanted pixels exactly.
#pragma once

#include "adapters/engine.h"

namespace dispatcher::blender {

struct Border {
  float min_x = 0, max_x = 1, min_y = 0, max_y = 1;
};

// The border whose pixels are exactly `rect` (top-left origin, half-open) of a width x height
// frame: edge pixel p becomes (p + 0.5) / size, the far edge exactly 1.
Border border_for(const Rect& rect, int width, int height);

// What Blender makes of one border edge: the pixel int(edge * size), computed as Blender does.
int blender_pixel(float edge, int size);

}  // namespace dispatcher::blender
