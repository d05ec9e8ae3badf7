#include "adapters/builtin/render/camera.h"

#include "adapters/builtin/render/sampling.h"
#include "adapters/engine.h"

#include <cmath>
#include <numbers>

namespace dispatcher::builtin {

void set_camera_angle(CameraSpec& c, double angle) {
  const double half = angle * std::numbers::pi / 360;
  c.direction = normalize(c.direction) * (0.5 * length(c.right) / std::tan(half));
}

void aim_camera(CameraSpec& c, Vec3 target) {
  const double dl = length(c.direction), ul = length(c.up), rl = length(c.right);
  const double handedness = dot(cross(c.up, c.direction), c.right);
  const Vec3 view = target - c.location;
  if (length(view) == 0)
    throw Error(c.loc.prefix() + "camera: look_at is the same point as location");
  const Vec3 dir = normalize(view);
  Vec3 r = cross(c.sky, dir);
  if (length(r) < 1e-12 * length(c.sky)) {
    // Looking along the sky: POV-Ray keeps the supplied (or default) right vector as it is
    // (and then turns it over like any other when the given vectors were not left-handed:
    // a top-down `location <0, 10, 0> look_at 0 up z right x` shows +z up, +x to the left,
    // measured against povray).
    r = c.right - dir * dot(c.right, dir);
    if (length(r) < 1e-12 * rl)
      throw Error(c.loc.prefix() +
                  "camera: the sky and right vectors are both parallel to the viewing direction "
                  "(look_at)");
  }
  const Vec3 right = normalize(r);
  c.up = normalize(cross(dir, right)) * ul;
  c.direction = dir * dl;
  c.right = right * (handedness > 0 ? rl : -rl);
}

void size_orthographic(CameraSpec& c, Vec3 look_at) {
  const double k1 = length(look_at - c.location), k2 = length(c.direction);
  if (k1 > 1e-10 && k2 > 1e-10) {
    c.right = c.right * (k1 / k2);
    c.up = c.up * (k1 / k2);
  }
}

void move_camera(CameraSpec& c, const Transform& t) {
  c.location = t.point(c.location);
  c.direction = t.vector(c.direction);
  c.up = t.vector(c.up);
  c.right = t.vector(c.right);
  if (c.focal_point) c.focal_point = t.point(*c.focal_point);
}

void settle_camera(CameraSpec& c) {
  if (c.in_order) return;
  const bool perspective = c.type == CameraSpec::Type::Perspective;
  const bool orthographic = c.type == CameraSpec::Type::Orthographic;
  if (c.angle && (perspective || orthographic)) set_camera_angle(c, *c.angle);
  if (c.look_at) aim_camera(c, *c.look_at);
  // An orthographic camera given no up and no right, or given an angle, shows what the
  // perspective camera would at the distance of look_at (POV-Ray's rule; look_at defaults to
  // <0, 0, 1>).
  if (orthographic && ((!c.up_given && !c.right_given) || c.angle))
    size_orthographic(c, c.look_at.value_or(Vec3(0, 0, 1)));
  move_camera(c, c.transform);
  c.transform = Transform();
  c.in_order = true;
}

Camera::Camera(const CameraSpec& given, int width, int height) : width_(width), height_(height) {
  CameraSpec spec = given;
  if (length(spec.direction) == 0 || length(spec.up) == 0 || length(spec.right) == 0) {
    throw Error(spec.loc.prefix() + "camera: direction, up and right must not be zero vectors");
  }
  type_ = spec.type;
  orthographic_ = spec.type == CameraSpec::Type::Orthographic;
  const bool perspective = spec.type == CameraSpec::Type::Perspective;
  if (!perspective && spec.aperture > 0) {
    throw Error(spec.loc.prefix() +
                (orthographic_ ? "camera: focal blur with 'orthographic'"
                               : "camera: focal blur with a camera other than perspective") +
                " is outside the built-in engine's subset (try --engine povray)");
  }
  // angle sets the direction's length so that right spans the horizontal field of view; the
  // other projections read it as their field of view (POV-Ray's default 90 degrees; the
  // spherical camera's 360 by half its horizontal angle).
  if (!perspective && !orthographic_) {
    angle_ = spec.angle.value_or(spec.type == CameraSpec::Type::Spherical ? 360 : 90);
    v_angle_ = spec.v_angle.value_or(spec.type == CameraSpec::Type::Spherical ? angle_ / 2 : 180);
  }
  settle_camera(spec);
  location_ = spec.location;
  direction_ = spec.direction;
  right_ = spec.right;
  up_ = spec.up;
  forward_ = normalize(direction_);
  // POV-Ray's aspect ratio per projection, from the vectors' lengths; most projections then
  // use the vectors' directions only.
  length_right_ = length(right_);
  length_up_ = length(up_);
  using T = CameraSpec::Type;
  bool normalise = true;
  switch (type_) {
    case T::Cylinder1:
    case T::Cylinder3:
      aspect_ = length_up_;
      break;
    case T::Cylinder2:
    case T::Cylinder4:
      aspect_ = length_right_;
      break;
    case T::UltraWideAngle:
      aspect_ = length_up_ / length_right_;
      break;
    case T::Omnimax:
    case T::Fisheye:
      aspect_ = length_right_ / length_up_;
      break;
    default:
      aspect_ = length_right_ / length_up_;
      normalise = false;
  }
  if (normalise) {
    right_ = normalize(right_);
    up_ = normalize(up_);
    direction_ = forward_;
  }
  if (spec.aperture > 0) {
    lens_radius_ = spec.aperture / 2;
    const Vec3 focus = spec.focal_point.value_or(Vec3(0, 0, 0));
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
  if (type_ != CameraSpec::Type::Perspective) return projected(sx, sy);
  const Vec3 d = direction_ + right_ * sx + up_ * sy;
  if (lens_radius_ == 0) return {location_, normalize(d)};
  // Thin lens: every ray through the pixel meets at its point on the focal plane.
  const Vec3 focus = location_ + d * (focal_distance_ / dot(d, forward_));
  double dx, dy;
  sample_disk(lens_u, lens_v, dx, dy);
  const Vec3 o = location_ + lens_x_ * (dx * lens_radius_) + lens_y_ * (dy * lens_radius_);
  return {o, normalize(focus - o)};
}

namespace {

// v turned by `angle` radians about the unit axis a (Rodrigues' formula, POV-Ray's
// Compute_Axis_Rotation_Transform).
Vec3 turned(Vec3 v, Vec3 a, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return v * c + cross(a, v) * s + a * (dot(a, v) * (1 - c));
}

// Polar angle of (x, y) as POV-Ray computes it for its round projections.
double polar(double x, double y, double rad) {
  if (rad == 0) return 0;
  return x < 0 ? std::numbers::pi - std::asin(y / rad) : std::asin(y / rad);
}

}  // namespace

// x, y in [-1/2, 1/2], y up (POV-Ray's x0 and y0).
Ray Camera::projected(double x, double y) const {
  using T = CameraSpec::Type;
  constexpr double kDeg = std::numbers::pi / 180;
  const Ray none{location_, {0, 0, 0}};
  switch (type_) {
    case T::Fisheye: {
      const double x0 = 2 * x * length_right_, y0 = 2 * y * length_up_;
      const double rad = std::sqrt(x0 * x0 + y0 * y0);
      if (rad > 1) return none;
      const double phi = polar(x0, y0, rad), theta = rad * angle_ * kDeg / 2;
      const Vec3 d = right_ * (std::cos(phi) * std::sin(theta)) +
                     up_ * (std::sin(phi) * std::sin(theta)) + direction_ * std::cos(theta);
      return {location_, normalize(d)};
    }
    case T::Omnimax: {
      double x0 = 2 * x, y0 = 2 * y;
      if (aspect_ > 1) {
        if (aspect_ > 1.283458) {
          x0 *= aspect_ / 1.283458;
          y0 = (y0 - 1) / 1.283458 + 1;
        } else {
          y0 = (y0 - 1) / aspect_ + 1;
        }
      } else {
        y0 /= aspect_;
      }
      const double rad = std::sqrt(x0 * x0 + y0 * y0);
      if (rad > 1) return none;
      const double phi = polar(x0, y0, rad);
      const double theta =
          1.411269 * rad - 0.09439 * rad * rad * rad + 0.25674 * rad * rad * rad * rad * rad;
      const double cx = std::cos(phi), sx = std::sin(phi), cy = std::cos(theta),
                   sy = std::sin(theta);
      if (sx * sy < std::tan(135 * kDeg) * cy) return none;  // 45 degrees below the axis
      return {location_, normalize(right_ * (cx * sy) + up_ * (sx * sy) + direction_ * cy)};
    }
    case T::Panoramic: {
      const double a = (1 - (x + 0.5)) * std::numbers::pi, b = std::numbers::pi * y;
      const double ty = std::abs(std::numbers::pi / 2 - std::abs(b)) < 1e-10
                            ? (b > 0 ? 2e10 : -2e10)
                            : std::tan(b);
      return {location_, normalize(right_ * std::cos(a) + up_ * ty + direction_ * std::sin(a))};
    }
    case T::UltraWideAngle: {
      const double a = x * angle_ * kDeg, b = y * angle_ * aspect_ * kDeg;
      return {location_, normalize(right_ * std::sin(a) + up_ * std::sin(b) +
                                   direction_ * (std::cos(a) * std::cos(b)))};
    }
    case T::Cylinder1: {
      const double a = x * angle_ * kDeg;
      return {location_,
              normalize(right_ * std::sin(a) + up_ * (y * aspect_) + direction_ * std::cos(a))};
    }
    case T::Cylinder2: {
      const double b = y * angle_ * kDeg;
      return {location_,
              normalize(right_ * (x * aspect_) + up_ * std::sin(b) + direction_ * std::cos(b))};
    }
    case T::Cylinder3: {
      const double a = x * angle_ * kDeg;
      return {location_ + up_ * (y * aspect_),
              normalize(right_ * std::sin(a) + direction_ * std::cos(a))};
    }
    case T::Cylinder4: {
      const double b = y * angle_ * kDeg;
      return {location_ + right_ * (x * aspect_),
              normalize(up_ * std::sin(b) + direction_ * std::cos(b))};
    }
    case T::Spherical: {
      // Latitude about right, then longitude about up.
      const double lat = y * v_angle_ * kDeg, lon = x * angle_ * kDeg;
      const Vec3 v = turned(direction_, normalize(right_), -lat);
      return {location_, normalize(turned(v, normalize(up_), lon))};
    }
    default:
      return none;
  }
}

}  // namespace dispatcher::builtin
