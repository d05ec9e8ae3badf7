#include "adapters/builtin/render/sampling.h"

#include <cmath>
#include <numbers>

namespace dispatcher::builtin {

void sample_disk(double u1, double u2, double& dx, double& dy) {
  const double a = 2 * u1 - 1, b = 2 * u2 - 1;
  if (a == 0 && b == 0) {
    dx = dy = 0;
    return;
  }
  double r, phi;
  if (std::abs(a) > std::abs(b)) {
    r = a;
    phi = (std::numbers::pi / 4) * (b / a);
  } else {
    r = b;
    phi = (std::numbers::pi / 2) - (std::numbers::pi / 4) * (a / b);
  }
  dx = r * std::cos(phi);
  dy = r * std::sin(phi);
}

void orthonormal_basis(Vec3 n, Vec3& s, Vec3& t) {
  const double sign = std::copysign(1.0, n.z);
  const double a = -1 / (sign + n.z);
  const double b = n.x * n.y * a;
  s = {1 + sign * n.x * n.x * a, sign * b, -sign * n.x};
  t = {b, sign + n.y * n.y * a, -n.y};
}

Vec3 sample_cosine_hemisphere(Vec3 n, double u1, double u2) {
  double dx, dy;
  sample_disk(u1, u2, dx, dy);
  const double dz = std::sqrt(std::max(0.0, 1 - dx * dx - dy * dy));
  Vec3 s, t;
  orthonormal_basis(n, s, t);
  return s * dx + t * dy + n * dz;
}

}  // namespace dispatcher::builtin
