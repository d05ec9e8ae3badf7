// POV-Ray's perspective and orthographic cameras: location, direction, up, right, sky,
// look_at, angle, with its defaults (left-handed, +y up, +z into the screen,
// right <1.33,0,0>), plus a thin lens when aperture > 0. The image plane is
// direction + x*right + y*up for x, y in [-1/2, 1/2]; an orthographic camera sends parallel
// rays along direction from location + x*right + y*up.
#pragma once

#include "adapters/builtin/geometry/shapes.h"
#include "adapters/builtin/sdl/scene.h"

namespace dispatcher::builtin {

class Camera {
public:
  Camera() = default;
  // Throws dispatcher::Error for degenerate vectors.
  Camera(const CameraSpec& spec, int width, int height);

  bool has_lens() const { return lens_radius_ > 0; }
  // film_x, film_y: continuous pixel coordinates, y down, (0, 0) the top-left corner.
  // lens_u, lens_v: used only when has_lens().
  Ray generate(double film_x, double film_y, double lens_u, double lens_v) const;

  Vec3 location() const { return location_; }

private:
  bool orthographic_ = false;
  Vec3 location_, direction_{0, 0, 1}, right_{1.33, 0, 0}, up_{0, 1, 0};
  double width_ = 1, height_ = 1;
  double lens_radius_ = 0, focal_distance_ = 1;
  Vec3 forward_{0, 0, 1}, lens_x_{1, 0, 0}, lens_y_{0, 1, 0};
};

}  // namespace dispatcher::builtin
