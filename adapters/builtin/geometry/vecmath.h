// Small value types the tracer is built from: 3-vectors, RGB colours, affine transforms,
// and the rounding-error bounds (pbrt-v4's gamma(n)) that hit points carry.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

namespace dispatcher::builtin {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}
  constexpr explicit Vec3(double s) : x(s), y(s), z(s) {}
  double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  double& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
};

inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
inline Vec3 operator*(Vec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline Vec3 operator*(double s, Vec3 a) { return a * s; }
inline Vec3 operator/(Vec3 a, double s) { return {a.x / s, a.y / s, a.z / s}; }
inline Vec3 mul(Vec3 a, Vec3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double length(Vec3 a) { return std::sqrt(dot(a, a)); }
inline Vec3 normalize(Vec3 a) { return a / length(a); }
inline Vec3 vabs(Vec3 a) { return {std::abs(a.x), std::abs(a.y), std::abs(a.z)}; }
inline Vec3 vmin(Vec3 a, Vec3 b) {
  return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
}
inline Vec3 vmax(Vec3 a, Vec3 b) {
  return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}
inline double max_abs(Vec3 a) { return std::max({std::abs(a.x), std::abs(a.y), std::abs(a.z)}); }
// Mirror direction d about normal n (both pointing either way; n unit length).
inline Vec3 reflect(Vec3 d, Vec3 n) { return d - n * (2 * dot(d, n)); }

// Bound on the relative error of n chained operations, each rounded to nearest with unit
// roundoff u (pbrt-v4's gamma(n)); rounding_gamma is it for doubles (u = 2^-53):
// |fl(x) - x| <= rounding_gamma(n) * |x|.
constexpr double gamma_bound(int n, double u) { return n * u / (1 - n * u); }
constexpr double rounding_gamma(int n) {
  return gamma_bound(n, std::numeric_limits<double>::epsilon() * 0.5);
}

// The neighbouring doubles of x (infinities and NaN stay put): one step of the bit pattern,
// which for doubles of one sign orders like the values (std::nextafter is a library call).
inline double next_double_up(double x) {
  if (!(x < std::numeric_limits<double>::infinity())) return x;
  if (x == 0) return std::numeric_limits<double>::denorm_min();
  auto bits = std::bit_cast<std::uint64_t>(x);
  bits = x > 0 ? bits + 1 : bits - 1;
  return std::bit_cast<double>(bits);
}
inline double next_double_down(double x) { return -next_double_up(-x); }

// Linear RGB radiance or reflectance.
struct Color {
  double r = 0, g = 0, b = 0;
  constexpr Color() = default;
  constexpr Color(double r_, double g_, double b_) : r(r_), g(g_), b(b_) {}
  constexpr explicit Color(double s) : r(s), g(s), b(s) {}
  Color& operator+=(Color c) {
    r += c.r;
    g += c.g;
    b += c.b;
    return *this;
  }
  Color& operator*=(Color c) {
    r *= c.r;
    g *= c.g;
    b *= c.b;
    return *this;
  }
  Color& operator*=(double s) {
    r *= s;
    g *= s;
    b *= s;
    return *this;
  }
  double max() const { return std::max({r, g, b}); }
  double average() const { return (r + g + b) / 3; }
  bool is_black() const { return r == 0 && g == 0 && b == 0; }
  bool is_finite() const { return std::isfinite(r) && std::isfinite(g) && std::isfinite(b); }
};
inline Color operator+(Color a, Color b) { return {a.r + b.r, a.g + b.g, a.b + b.b}; }
inline Color operator-(Color a, Color b) { return {a.r - b.r, a.g - b.g, a.b - b.b}; }
inline Color operator*(Color a, Color b) { return {a.r * b.r, a.g * b.g, a.b * b.b}; }
inline Color operator*(Color a, double s) { return {a.r * s, a.g * s, a.b * s}; }
inline Color operator*(double s, Color a) { return a * s; }
inline Color operator/(Color a, double s) { return {a.r / s, a.g / s, a.b / s}; }
// POV-Ray's grey value of a colour (its luminance weights).
inline double greyscale(Color c) { return 0.297 * c.r + 0.589 * c.g + 0.114 * c.b; }

// Row-major 3x4 affine matrix: p' = M * (p, 1).
struct Matrix34 {
  double m[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
  Vec3 point(Vec3 p) const {
    return {m[0][0] * p.x + m[0][1] * p.y + m[0][2] * p.z + m[0][3],
            m[1][0] * p.x + m[1][1] * p.y + m[1][2] * p.z + m[1][3],
            m[2][0] * p.x + m[2][1] * p.y + m[2][2] * p.z + m[2][3]};
  }
  Vec3 vector(Vec3 v) const {
    return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
            m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
  }
  // Absolute error bound of point(p) when p itself is only known to within +-e (pbrt-v4's
  // rule for transforming a point with error): the rounding of the products and sums, plus e
  // carried through the matrix.
  Vec3 point_error(Vec3 p, Vec3 e) const {
    constexpr double g3 = rounding_gamma(3);
    Vec3 r;
    for (int i = 0; i < 3; ++i) {
      const double rounding = std::abs(m[i][0] * p.x) + std::abs(m[i][1] * p.y) +
                              std::abs(m[i][2] * p.z) + std::abs(m[i][3]);
      const double carried =
          std::abs(m[i][0]) * e.x + std::abs(m[i][1]) * e.y + std::abs(m[i][2]) * e.z;
      r[i] = g3 * rounding + (1 + g3) * carried;
    }
    return r;
  }
  // Multiplies by the transpose of the linear part: with the inverse matrix this maps
  // object-space normals to world space.
  Vec3 transpose_vector(Vec3 v) const {
    return {m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z,
            m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
            m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z};
  }
};

// a * b: apply b first, then a.
inline Matrix34 operator*(const Matrix34& a, const Matrix34& b) {
  Matrix34 r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 4; ++j) {
      double s = a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j] + a.m[i][2] * b.m[2][j];
      if (j == 3) s += a.m[i][3];
      r.m[i][j] = s;
    }
  }
  return r;
}

// An affine transform with its inverse, so that both directions stay exact products of
// the elementary POV-Ray transforms (never a numerically inverted matrix).
struct Transform {
  Matrix34 fwd, inv;

  static Transform translate(Vec3 t) {
    Transform r;
    r.fwd.m[0][3] = t.x;
    r.fwd.m[1][3] = t.y;
    r.fwd.m[2][3] = t.z;
    r.inv.m[0][3] = -t.x;
    r.inv.m[1][3] = -t.y;
    r.inv.m[2][3] = -t.z;
    return r;
  }
  static Transform scale(Vec3 s) {  // caller rejects zero components
    Transform r;
    r.fwd.m[0][0] = s.x;
    r.fwd.m[1][1] = s.y;
    r.fwd.m[2][2] = s.z;
    r.inv.m[0][0] = 1 / s.x;
    r.inv.m[1][1] = 1 / s.y;
    r.inv.m[2][2] = 1 / s.z;
    return r;
  }
  // One axis, angle in degrees, with POV-Ray's matrices (the usual ones; in a left-handed
  // system they turn clockwise looking down the axis towards the origin).
  static Transform rotate_axis(int axis, double degrees) {
    const double a = degrees * std::numbers::pi / 180, c = std::cos(a), s = std::sin(a);
    Transform r;
    const int i = (axis + 1) % 3, j = (axis + 2) % 3;
    r.fwd.m[i][i] = c;
    r.fwd.m[i][j] = -s;
    r.fwd.m[j][i] = s;
    r.fwd.m[j][j] = c;
    r.inv.m[i][i] = c;
    r.inv.m[i][j] = s;
    r.inv.m[j][i] = -s;
    r.inv.m[j][j] = c;
    return r;
  }
  Transform inverted() const { return {inv, fwd}; }
  // POV-Ray's `rotate <a,b,c>`: about x, then y, then z.
  static Transform rotate(Vec3 degrees) {
    return rotate_axis(2, degrees.z) * (rotate_axis(1, degrees.y) * rotate_axis(0, degrees.x));
  }
  // Rotation by `degrees` about `axis` (vaxis_rotate; the same sense as `rotate`).
  static Transform rotate_about(Vec3 axis, double degrees) {
    const Vec3 k = normalize(axis);
    const double a = degrees * std::numbers::pi / 180, c = std::cos(a), s = std::sin(a);
    Transform r;
    const double kk[3] = {k.x, k.y, k.z};
    const double ks[3][3] = {{0, -k.z, k.y}, {k.z, 0, -k.x}, {-k.y, k.x, 0}};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        const double v = (i == j ? c : 0) + s * ks[i][j] + (1 - c) * kk[i] * kk[j];
        r.fwd.m[i][j] = v;
        r.inv.m[j][i] = v;  // a rotation's inverse is its transpose
      }
    }
    return r;
  }
  // POV-Ray's `matrix <v0, ..., v11>`: rows are the images of x, y, z and the translation
  // (p' = p.x * row0 + p.y * row1 + p.z * row2 + row3). False if it cannot be inverted.
  static bool from_matrix(const double v[12], Transform& out) {
    Transform r;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r.fwd.m[i][j] = v[3 * j + i];
      r.fwd.m[i][3] = v[9 + i];
    }
    const auto& m = r.fwd.m;
    const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                       m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                       m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    double scale = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) scale = std::max(scale, std::abs(m[i][j]));
    if (!(std::abs(det) > 1e-14 * scale * scale * scale)) return false;
    double inv[3][3];
    inv[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    inv[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det;
    inv[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det;
    inv[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) / det;
    inv[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
    inv[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det;
    inv[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) / det;
    inv[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det;
    inv[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r.inv.m[i][j] = inv[i][j];
      r.inv.m[i][3] = -(inv[i][0] * m[0][3] + inv[i][1] * m[1][3] + inv[i][2] * m[2][3]);
    }
    out = r;
    return true;
  }
  friend Transform operator*(const Transform& a, const Transform& b) {
    return {a.fwd * b.fwd, b.inv * a.inv};
  }
  Vec3 point(Vec3 p) const { return fwd.point(p); }
  Vec3 vector(Vec3 v) const { return fwd.vector(v); }
  Vec3 normal(Vec3 n) const { return inv.transpose_vector(n); }
  bool is_identity() const {
    const Matrix34 id;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j)
        if (fwd.m[i][j] != id.m[i][j]) return false;
    return true;
  }
};

}  // namespace dispatcher::builtin
