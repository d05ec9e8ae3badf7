// POV-Ray's cameras: location, direction, up, right, sky, look_at, angle, with its defaults
// (left-handed, +y up, +z into the screen, right <1.33,0,0>), plus a thin lens when
// aperture > 0. The perspective image plane is direction + x*right + y*up for x, y in
// [-1/2, 1/2]; an orthographic camera sends parallel rays along direction from
// location + x*right + y*up; fisheye, ultra_wide_angle, omnimax, panoramic, the four
// cylinders and spherical map x and y to angles by POV-Ray's formulas.
#pragma once

#include "adapters/builtin/geometry/shapes.h"
#include "adapters/builtin/sdl/scene.h"

namespace dispatcher::builtin {

// POV-Ray's camera steps on a spec's vectors. The camera takes them in POV-Ray 3.5's fixed
// order (angle, look_at, the orthographic size, then the transforms); in a scene of #version
// below 3.5 the parser takes each where it is written (CameraSpec::in_order).
// angle: the direction's length so that right spans `angle` degrees.
void set_camera_angle(CameraSpec& c, double angle);
// look_at: direction, up and right turned to look from the location at `target` with the
// sky up, keeping their lengths and handedness. Throws dispatcher::Error when it cannot.
void aim_camera(CameraSpec& c, Vec3 target);
// orthographic: right and up scaled to show what the perspective camera would at the
// distance of `look_at`.
void size_orthographic(CameraSpec& c, Vec3 look_at);
// A transform: the location, direction, up, right and focal point (not the sky, as in
// POV-Ray).
void move_camera(CameraSpec& c, const Transform& t);
// All of them in POV-Ray 3.5's order, the vectors then as they end (c.in_order); nothing for
// a spec already in order.
void settle_camera(CameraSpec& c);

class Camera {
public:
  Camera() = default;
  // Throws dispatcher::Error for degenerate vectors.
  Camera(const CameraSpec& spec, int width, int height);

  bool has_lens() const { return lens_radius_ > 0; }
  // film_x, film_y: continuous pixel coordinates, y down, (0, 0) the top-left corner.
  // lens_u, lens_v: used only when has_lens(). A pixel the projection does not cover (outside
  // a fisheye's circle) gets a ray of zero direction: it stays black.
  Ray generate(double film_x, double film_y, double lens_u, double lens_v) const;
  static bool covered(const Ray& r) { return r.d.x != 0 || r.d.y != 0 || r.d.z != 0; }

  Vec3 location() const { return location_; }

private:
  Ray projected(double x, double y) const;  // the non-perspective, non-orthographic types

  CameraSpec::Type type_ = CameraSpec::Type::Perspective;
  bool orthographic_ = false;
  double angle_ = 90, v_angle_ = 180;  // degrees
  double aspect_ = 1, length_right_ = 1, length_up_ = 1;
  Vec3 location_, direction_{0, 0, 1}, right_{1.33, 0, 0}, up_{0, 1, 0};
  double width_ = 1, height_ = 1;
  double lens_radius_ = 0, focal_distance_ = 1;
  Vec3 forward_{0, 0, 1}, lens_x_{1, 0, 0}, lens_y_{0, 1, 0};
};

}  // namespace dispatcher::builtin
