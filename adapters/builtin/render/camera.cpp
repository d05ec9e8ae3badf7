#include "adapters/builtin/render/camera.h"

#include "adapters/builtin/render/sampling.h"
#include "adapters/engine.h"

#include <cmath>
#include <numbers>

namespace dispatcher::builtin {

Camera::Camera(const CameraSpec& spec, int width, int height) : width_(width), height_(height) {
  Vec3 loc = spec.location, dir = spec.direction, up = spec.up, right = spec.right;
  if (length(dir) == 0 || length(up) == 0 || length(right) == 0) {
    throw Error(spec.loc.prefix() + "camera: direction, up and right must not be zero vectors");
  }
  orthographic_ = spec.type == CameraSpec::Type::Orthographic;
  if (orthographic_ && spec.angle) {
    throw Error(spec.loc.prefix() + "camera: 'angle' with 'orthographic'" +
                " is outside the built-in engine's subset (try --engine povray); size the view "
                "with 'right' and 'up'");
  }
  if (orthographic_ && spec.aperture > 0) {
    throw Error(spec.loc.prefix() +
                "camera: focal blur with 'orthographic' is outside the "
                "built-in engine's subset (try --engine povray)");
  }
  // angle sets the direction's length so that right spans the horizontal field of view.
  if (spec.angle) {
    const double half = *spec.angle * std::numbers::pi / 360;
    dir = normalize(dir) * (0.5 * length(right) / std::tan(half));
  }
  // look_at turns the camera, keeping the vectors' lengths and handedness (POV-Ray's rule).
  if (spec.look_at) {
    const double dl = length(dir), ul = length(up), rl = length(right);
    const double handedness = dot(cross(up, dir), right);
    const Vec3 view = *spec.look_at - loc;
    if (length(view) == 0)
      throw Error(spec.loc.prefix() + "camera: look_at is the same point as location");
    dir = normalize(view);
    Vec3 r = cross(spec.sky, dir);
    if (length(r) < 1e-12 * length(spec.sky)) {
      // Looking along the sky: POV-Ray keeps the supplied (or default) right vector's
      // direction, taken left-handed here as the cross product would be.
      r = handedness > 0 ? right : -right;
      r = r - dir * dot(r, dir);
      if (length(r) < 1e-12 * rl)
        throw Error(spec.loc.prefix() +
                    "camera: the sky and right vectors are both parallel to the viewing direction "
                    "(look_at)");
    }
    right = normalize(r);
    up = normalize(cross(dir, right));
    dir = dir * dl;
    right = right * (handedness > 0 ? rl : -rl);
    up = up * ul;
  }
  const Transform& t = spec.transform;
  location_ = t.point(loc);
  direction_ = t.vector(dir);
  right_ = t.vector(right);
  up_ = t.vector(up);
  forward_ = normalize(direction_);
  if (spec.aperture > 0) {
    lens_radius_ = spec.aperture / 2;
    const Vec3 focus = t.point(spec.focal_point.value_or(Vec3(0, 0, 0)));
    focal_distance_ = dot(focus - location_, forward_);
    if (!(focal_distance_ > 0)) {
      throw Error(spec.loc.prefix() + "camera: focal_point must lie in front of the camera");
    }
    lens_x_ = normalize(right_);
    lens_y_ = normalize(up_);
  }
}

Ray Camera::generate(double film_x, double film_y, double lens_u, double lens_v) const {
  const double sx = film_x / width_ - 0.5, sy = 0.5 - film_y / height_;
  if (orthographic_) return {location_ + right_ * sx + up_ * sy, forward_};
  const Vec3 d = direction_ + right_ * sx + up_ * sy;
  if (lens_radius_ == 0) return {location_, normalize(d)};
  // Thin lens: every ray through the pixel meets at its point on the focal plane.
  const Vec3 focus = location_ + d * (focal_distance_ / dot(d, forward_));
  double dx, dy;
  sample_disk(lens_u, lens_v, dx, dy);
  const Vec3 o = location_ + lens_x_ * (dx * lens_radius_) + lens_y_ * (dy * lens_radius_);
  return {o, normalize(focus - o)};
}

}  // namespace dispatcher::builtin
