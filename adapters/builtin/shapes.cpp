#include "adapters/builtin/shapes.h"

namespace dispatcher::builtin {

namespace {

// Outward normal of an axis-aligned box at a point on it: the face the point is nearest to,
// measured relative to the box's half size so that flat boxes work too.
Vec3 box_normal(Vec3 lo, Vec3 hi, Vec3 p) {
  const Vec3 c = (lo + hi) * 0.5, h = (hi - lo) * 0.5;
  int axis = 0;
  double best = -1;
  for (int i = 0; i < 3; ++i) {
    const double s = h[i] > 0 ? std::abs(p[i] - c[i]) / h[i] : kInfinity;
    if (s > best) {
      best = s;
      axis = i;
    }
  }
  Vec3 n;
  n[axis] = p[axis] >= c[axis] ? 1 : -1;
  return n;
}

Bounds transformed_bounds(const Transform& t, Vec3 lo, Vec3 hi) {
  Bounds b;
  for (int i = 0; i < 8; ++i) {
    b.extend(t.point({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z}));
  }
  return b;
}

}  // namespace

Vec3 surface_normal(const Primitive& p, const std::vector<Transform>& xf, Vec3 point) {
  switch (p.type) {
    case ShapeType::Sphere: return normalize(point - p.a);
    case ShapeType::Box: return box_normal(p.a, p.b, point);
    case ShapeType::Triangle: return normalize(cross(p.b - p.a, p.c - p.a));
    case ShapeType::Plane: return p.a;
    case ShapeType::TransformedSphere:
    case ShapeType::TransformedBox: {
      const Transform& t = xf[p.transform];
      const Vec3 q = t.inv.point(point);
      const Vec3 n = p.type == ShapeType::TransformedSphere ? q - p.a : box_normal(p.a, p.b, q);
      return normalize(t.normal(n));
    }
  }
  return {0, 0, 1};
}

Bounds primitive_bounds(const Primitive& p, const std::vector<Transform>& xf) {
  Bounds b;
  switch (p.type) {
    case ShapeType::Sphere:
      b.extend(p.a - Vec3(p.radius));
      b.extend(p.a + Vec3(p.radius));
      break;
    case ShapeType::Box:
      b.extend(p.a);
      b.extend(p.b);
      break;
    case ShapeType::Triangle:
      b.extend(p.a);
      b.extend(p.b);
      b.extend(p.c);
      break;
    case ShapeType::TransformedSphere:
      b = transformed_bounds(xf[p.transform], p.a - Vec3(p.radius), p.a + Vec3(p.radius));
      break;
    case ShapeType::TransformedBox:
      b = transformed_bounds(xf[p.transform], p.a, p.b);
      break;
    case ShapeType::Plane:
      b.extend(Vec3(-kInfinity));
      b.extend(Vec3(kInfinity));
      break;
  }
  return b;
}

}  // namespace dispatcher::builtin
