#include "adapters/builtin/geometry/blob.h"

#include "adapters/builtin/geometry/polynomial.h"
#include "adapters/builtin/geometry/roots.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace dispatcher::builtin {

namespace {

constexpr double kHuge = std::numeric_limits<double>::infinity();

// The element's squared distance at q (element space) and its gradient there; false where
// the element has no field (outside its region).
bool element_distance(const BlobElement& e, Vec3 q, double& s, Vec3& ds) {
  switch (e.kind) {
    case BlobElement::Kind::Sphere:
      break;
    case BlobElement::Kind::Cylinder:
      if (!(q.z >= 0 && q.z <= e.length)) return false;
      q.z = 0;
      break;
    case BlobElement::Kind::BaseCap:
      if (!(q.z <= 0)) return false;
      break;
    case BlobElement::Kind::ApexCap:
      q.z -= e.length;
      if (!(q.z >= 0)) return false;
      break;
  }
  s = dot(q, q);
  ds = q * 2;
  return s < e.radius2;
}

// The part of the ray o + t d (element space) inside the element's region, and its squared
// distance along it, A t^2 + B t + C. False when the ray misses the region.
bool element_interval(const BlobElement& e, Vec3 o, Vec3 d, double& t0, double& t1, double& A,
                      double& B, double& C) {
  const bool cylinder = e.kind == BlobElement::Kind::Cylinder;
  if (e.kind == BlobElement::Kind::ApexCap) o.z -= e.length;
  if (cylinder) {
    A = d.x * d.x + d.y * d.y;
    B = 2 * (o.x * d.x + o.y * d.y);
    C = o.x * o.x + o.y * o.y;
  } else {
    A = dot(d, d);
    B = 2 * dot(o, d);
    C = dot(o, o);
  }
  if (A == 0) {
    if (!(C < e.radius2)) return false;
    t0 = -kHuge;
    t1 = kHuge;
  } else {
    // The closest approach, then the half chord (stable for far rays).
    const double tc = -B / (2 * A);
    const double closest = C - B * B / (4 * A);
    const double h2 = (e.radius2 - closest) / A;
    if (!(h2 > 0)) return false;
    const double h = std::sqrt(h2);
    t0 = tc - h;
    t1 = tc + h;
  }
  // The slab of z the region allows.
  double zlo = -kHuge, zhi = kHuge;
  if (cylinder) {
    zlo = 0;
    zhi = e.length;
  } else if (e.kind == BlobElement::Kind::BaseCap) {
    zhi = 0;
  } else if (e.kind == BlobElement::Kind::ApexCap) {
    zlo = 0;
  }
  if (zlo > -kHuge || zhi < kHuge) {
    if (d.z == 0) {
      if (!(o.z >= zlo && o.z <= zhi)) return false;
    } else {
      double a = (zlo - o.z) / d.z, b = (zhi - o.z) / d.z;
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
    }
  }
  return t0 < t1 && std::isfinite(t0) && std::isfinite(t1);
}

// Extends the blob's bounds by an element-space box.
void extend_bounds(BlobShape& s, const Transform& space, Vec3 lo, Vec3 hi) {
  for (int i = 0; i < 8; ++i) {
    const Vec3 p = space.point({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
    s.lo = vmin(s.lo, p);
    s.hi = vmax(s.hi, p);
  }
}

struct Event {
  double t;
  std::size_t element;
  bool enter;
};

}  // namespace

void BlobShape::add_sphere(Vec3 centre, double radius, double strength,
                           const Transform& placement) {
  BlobElement e;
  e.kind = BlobElement::Kind::Sphere;
  e.space = placement * Transform::translate(centre);
  e.radius2 = radius * radius;
  e.c4 = strength / (e.radius2 * e.radius2);
  e.c2 = -2 * strength / e.radius2;
  e.c0 = strength;
  elements.push_back(e);
  extend_bounds(*this, e.space, Vec3(-radius), Vec3(radius));
}

void BlobShape::add_cylinder(Vec3 a, Vec3 b, double radius, double strength,
                             const Transform& placement) {
  const Vec3 axis = b - a;
  const double len = length(axis);
  const Vec3 w = axis / len;
  // Any two unit vectors across the axis: the field depends on the distance from it only.
  const Vec3 helper = std::abs(w.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
  const Vec3 u = normalize(cross(helper, w)), v = cross(w, u);
  Transform frame;
  const Vec3 cols[3] = {u, v, w};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      frame.fwd.m[i][j] = cols[j][i];
      frame.inv.m[j][i] = cols[j][i];  // a rotation's inverse is its transpose
    }
    frame.fwd.m[i][3] = a[i];
  }
  for (int j = 0; j < 3; ++j) frame.inv.m[j][3] = -dot(cols[j], a);
  BlobElement e;
  e.space = placement * frame;
  e.length = len;
  e.radius2 = radius * radius;
  e.c4 = strength / (e.radius2 * e.radius2);
  e.c2 = -2 * strength / e.radius2;
  e.c0 = strength;
  for (BlobElement::Kind k :
       {BlobElement::Kind::Cylinder, BlobElement::Kind::BaseCap, BlobElement::Kind::ApexCap}) {
    e.kind = k;
    elements.push_back(e);
  }
  extend_bounds(*this, e.space, Vec3(-radius), Vec3(radius, radius, len + radius));
}

double BlobShape::field(Vec3 p) const {
  double f = 0;
  for (const BlobElement& e : elements) {
    double s;
    Vec3 ds;
    if (element_distance(e, e.space.inv.point(p), s, ds)) f += (e.c4 * s + e.c2) * s + e.c0;
  }
  return f;
}

Vec3 BlobShape::gradient(Vec3 p) const {
  Vec3 g(0, 0, 0);
  for (const BlobElement& e : elements) {
    double s;
    Vec3 ds;
    if (element_distance(e, e.space.inv.point(p), s, ds))
      g = g + e.space.inv.transpose_vector(ds * (2 * e.c4 * s + e.c2));
  }
  return g;
}

int blob_roots(const BlobShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t, int max) {
  NearestRoots keep(t, max, tmin, tmax);
  // Where the ray enters and leaves each element.
  std::vector<Event> events;
  events.reserve(2 * s.elements.size());
  for (std::size_t i = 0; i < s.elements.size(); ++i) {
    const BlobElement& e = s.elements[i];
    double t0, t1, A, B, C;
    if (!element_interval(e, e.space.inv.point(o), e.space.inv.vector(d), t0, t1, A, B, C))
      continue;
    if (t1 <= tmin || t0 >= tmax) continue;
    events.push_back({t0, i, true});
    events.push_back({t1, i, false});
  }
  if (events.empty()) return 0;
  std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
  // The quartics in u = (t - first) / span, u in [0, 1], for their conditioning (POV-Ray
  // moves the ray's origin and scales its direction the same way).
  const double first = events.front().t, span = std::max(events.back().t - first, 1e-300);
  const Vec3 uo = o + d * first, ud = d * span;
  std::vector<std::array<double, 5>> quartic(s.elements.size());
  std::array<double, 5> sum{};
  int active = 0;
  double last_root = -kHuge;
  for (std::size_t k = 0; k + 1 < events.size(); ++k) {
    const Event& ev = events[k];
    std::array<double, 5>& q = quartic[ev.element];
    if (ev.enter) {
      const BlobElement& e = s.elements[ev.element];
      double t0, t1, A, B, C;
      element_interval(e, e.space.inv.point(uo), e.space.inv.vector(ud), t0, t1, A, B, C);
      q = {e.c4 * C * C + e.c2 * C + e.c0, 2 * e.c4 * B * C + e.c2 * B,
           e.c4 * (B * B + 2 * A * C) + e.c2 * A, 2 * e.c4 * A * B, e.c4 * A * A};
      for (int n = 0; n < 5; ++n) sum[n] += q[n];
      ++active;
    } else {
      for (int n = 0; n < 5; ++n) sum[n] -= q[n];
      if (--active == 0) sum = {};  // exactly nothing, without the sums' rounding
    }
    if (active == 0) continue;
    const double lo_t = std::max(ev.t, tmin), hi_t = std::min(events[k + 1].t, tmax);
    if (!(lo_t < hi_t)) continue;
    double a[5] = {sum[0] - s.threshold, sum[1], sum[2], sum[3], sum[4]};
    double roots[4];
    const int n =
        polynomial_roots_between(a, 4, (lo_t - first) / span, (hi_t - first) / span, roots);
    for (int i = 0; i < n; ++i) {
      const double x = first + roots[i] * span;
      if (x == last_root) continue;  // a root on the boundary of two pieces
      last_root = x;
      keep.keep(x);
    }
  }
  return keep.count();
}

bool blob_inside(const BlobShape& s, Vec3 q) { return s.field(q) > s.threshold - 1e-6; }

Vec3 blob_normal(const BlobShape& s, Vec3 q, double* distance) {
  const Vec3 g = s.gradient(q);
  const double slope = length(g);
  const double residual = std::abs(s.field(q) - s.threshold);
  *distance = slope > 0 ? residual / slope : kHuge;
  return -g;
}

}  // namespace dispatcher::builtin
