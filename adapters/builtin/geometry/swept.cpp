#include "adapters/builtin/geometry/swept.h"

#include "adapters/builtin/geometry/polynomial.h"
#include "adapters/builtin/geometry/roots.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dispatcher::builtin {

namespace {

constexpr double kHuge = std::numeric_limits<double>::infinity();

// Product of two polynomials (constant first) of degrees da and db, into out.
void multiply(const double* a, int da, const double* b, int db, double* out) {
  for (int i = 0; i <= da + db; ++i) out[i] = 0;
  for (int i = 0; i <= da; ++i)
    for (int j = 0; j <= db; ++j) out[i + j] += a[i] * b[j];
}

// The ray's squared distance from the y axis at t: ha t^2 + hb t + hc.
struct AxisDistance {
  double ha, hb, hc;
  AxisDistance(Vec3 o, Vec3 d)
      : ha(d.x * d.x + d.z * d.z), hb(2 * (o.x * d.x + o.z * d.z)), hc(o.x * o.x + o.z * o.z) {}
  double at(double t) const { return (ha * t + hb) * t + hc; }
  // The chord (t0, t1) of the ray within radius r of the axis; false if it stays outside.
  // A ray parallel to the axis has all of it or none.
  bool chord(double r, double& t0, double& t1) const {
    if (ha == 0) {
      t0 = -kHuge;
      t1 = kHuge;
      return hc <= r * r;
    }
    const double tc = -hb / (2 * ha);
    const double closest = at(tc);
    const double disc = (r * r - closest) / ha;
    if (disc < 0) return false;
    const double h = std::sqrt(disc);
    t0 = tc - h;
    t1 = tc + h;
    return true;
  }
};

// The crossings of the ray with a cap disc (the plane y = h) of a solid of revolution or a
// prism; on_cap says whether a point (x, z) of the plane is on the cap.
template <class F>
void cap_crossing(double h, Vec3 o, Vec3 d, NearestRoots& keep, const F& on_cap) {
  if (d.y == 0) return;
  const double t = (h - o.y) / d.y;
  if (on_cap(o.x + d.x * t, o.z + d.z * t)) keep.keep(t);
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Prism.

int prism_roots(const PrismShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t, int max) {
  NearestRoots keep(t, max, tmin, tmax);
  if (!s.open) {
    for (const double h : {s.height1, s.height2}) {
      if (s.conic && h == 0) continue;  // the apex: no cap
      const double scale = s.conic ? 1 / h : 1;
      cap_crossing(h, o, d, keep,
                   [&](double x, double z) { return s.curve.inside(x * scale, z * scale); });
    }
  }
  // The sides: the curve's points whose line (straight up, or through the origin for a conic
  // sweep) lies in the plane holding the ray and that direction.
  double a, b, c;
  if (s.conic) {
    const Vec3 n = cross(o, d);
    a = n.x;
    b = n.z;
    c = n.y;
  } else {
    a = d.z;
    b = -d.x;
    c = o.z * d.x - o.x * d.z;
  }
  if (a == 0 && b == 0) return keep.count();
  const double dd = dot(d, d), horizontal = d.x * d.x + d.z * d.z;
  s.curve.line_crossings(a, b, c, [&](std::size_t i, double u) {
    const CurveSegment& seg = s.curve.segments[i];
    const Point2 p = u == 0 ? seg.start : u == 1 ? seg.end : seg.at(u);
    if (!s.conic) {
      const double x = ((p.x - o.x) * d.x + (p.y - o.z) * d.z) / horizontal;
      const double y = o.y + d.y * x;
      if (y >= s.height1 && y <= s.height2) keep.keep(x);
      return;
    }
    // o + x d = h (p.x, 1, p.y), solved in the least-squares sense (it is consistent).
    const Vec3 line(p.x, 1, p.y);
    const double dl = dot(d, line), ll = dot(line, line), od = dot(o, d), ol = dot(o, line);
    const double det = dd * ll - dl * dl;
    if (!(std::abs(det) > 1e-14 * dd * ll)) return;  // the ray runs along the line
    const double x = (dl * ol - ll * od) / det, h = (dd * ol - dl * od) / det;
    if (h >= s.height1 && h <= s.height2) keep.keep(x);
  });
  return keep.count();
}

bool prism_inside(const PrismShape& s, Vec3 q) {
  if (!(q.y > s.height1 && q.y < s.height2)) return false;
  if (!s.conic) return s.curve.inside(q.x, q.z);
  return q.y != 0 && s.curve.inside(q.x / q.y, q.z / q.y);
}

Vec3 prism_normal(const PrismShape& s, Vec3 q, double* distance) {
  // The side: the nearest point of the curve (at q's height, for a conic sweep scaled back
  // to height 1), and how far q is beyond the heights.
  const double over = std::max({s.height1 - q.y, q.y - s.height2, 0.0});
  Vec3 n(0, 1, 0);
  double best = kHuge;
  const double scale = s.conic ? q.y : 1;
  if (scale != 0) {
    const Curve::Nearest near = s.curve.nearest(q.x / scale, q.z / scale);
    const Point2 m = s.curve.outward_normal(near);
    best = std::hypot(near.distance * std::abs(scale), over);
    if (s.conic) {
      const Point2 p = s.curve.segments[near.segment].at(near.s);
      n = Vec3(m.x, -(m.x * p.x + m.y * p.y), m.y) * (scale > 0 ? 1 : -1);
    } else {
      n = {m.x, 0, m.y};
    }
  }
  if (!s.open) {
    for (const double h : {s.height1, s.height2}) {
      const double gap = std::abs(q.y - h);
      if (gap >= best || (s.conic && h == 0)) continue;
      const double k = s.conic ? 1 / h : 1;
      if (!s.curve.inside(q.x * k, q.z * k)) continue;
      best = gap;
      n = {0, h == s.height1 ? -1.0 : 1.0, 0};
    }
  }
  *distance = best;
  return n;
}

void prism_box(const PrismShape& s, Vec3& lo, Vec3& hi) {
  if (!s.conic) {
    lo = {s.curve.lo.x, s.height1, s.curve.lo.y};
    hi = {s.curve.hi.x, s.height2, s.curve.hi.y};
    return;
  }
  lo = Vec3(kHuge);
  hi = Vec3(-kHuge);
  for (const double h : {s.height1, s.height2}) {
    for (const double u : {s.curve.lo.x, s.curve.hi.x}) {
      for (const double v : {s.curve.lo.y, s.curve.hi.y}) {
        lo = vmin(lo, Vec3(u * h, h, v * h));
        hi = vmax(hi, Vec3(u * h, h, v * h));
      }
    }
  }
}

// ---------------------------------------------------------------------------------------
// Lathe.

namespace {

// Newton steps on the pair (t, s) where the ray at t meets the segment turned about the axis
// at s: o.y + t d.y = y(s) and the squared distances from the axis agree. The starting pair
// comes from a polynomial that can be ill-conditioned for nearly horizontal rays; each step
// is kept only while the residual shrinks.
void polish_lathe_root(const CurveSegment& seg, const AxisDistance& axis, Vec3 o, Vec3 d, double& t,
                       double& s) {
  const double y_scale = std::max({seg.hi.y - seg.lo.y, std::abs(seg.hi.y), 1e-300});
  const double r_scale = std::max(seg.hi.x * seg.hi.x, 1e-300);
  auto residual = [&](double tt, double ss, double& e1, double& e2) {
    const Point2 p = seg.at(ss);
    e1 = o.y + tt * d.y - p.y;
    e2 = axis.at(tt) - p.x * p.x;
    return std::abs(e1) / y_scale + std::abs(e2) / r_scale;
  };
  double e1, e2;
  double err = residual(t, s, e1, e2);
  for (int i = 0; i < 4 && err > 0; ++i) {
    const Point2 p = seg.at(s), dp = seg.tangent(s);
    const double j00 = d.y, j01 = -dp.y, j10 = 2 * axis.ha * t + axis.hb, j11 = -2 * p.x * dp.x;
    const double det = j00 * j11 - j01 * j10;
    if (det == 0) break;
    const double nt = t + (-e1 * j11 + j01 * e2) / det;
    const double ns = s + (-j00 * e2 + e1 * j10) / det;
    if (!(ns >= -1e-6 && ns <= 1 + 1e-6)) break;
    double f1, f2;
    const double nerr = residual(nt, ns, f1, f2);
    if (!(nerr < err)) break;
    t = nt;
    s = ns;
    e1 = f1;
    e2 = f2;
    err = nerr;
  }
}

}  // namespace

int lathe_roots(const LatheShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t, int max) {
  NearestRoots keep(t, max, tmin, tmax);
  const AxisDistance axis(o, d);
  double c0, c1;
  const double reach = std::max(std::abs(s.curve.lo.x), std::abs(s.curve.hi.x));
  if (!axis.chord(reach, c0, c1)) return 0;
  // Nearly horizontal rays: the segment's heights at the ray's height give its radii there,
  // then the ray's distance from the axis gives t (polished after).
  const bool flat = std::abs(d.y) <= 1e-4 * length(d);
  const double y_flat = o.y + d.y * (axis.ha > 0 ? -axis.hb / (2 * axis.ha) : 0);
  for (const CurveSegment& seg : s.curve.segments) {
    const double r = std::max(std::abs(seg.lo.x), std::abs(seg.hi.x));
    double s0, s1;
    if (!axis.chord(r, s0, s1)) continue;
    if (d.y != 0) {
      const double ya = o.y + d.y * s0, yb = o.y + d.y * s1;
      if (std::max(ya, yb) < seg.lo.y || std::min(ya, yb) > seg.hi.y) continue;
    } else if (o.y < seg.lo.y || o.y > seg.hi.y) {
      continue;
    }
    double roots[kMaxRootDegree];
    if (!flat) {
      // a U^2 + b d.y U + c d.y^2 - d.y^2 R^2 = 0 with U = y(s) - o.y and R = r(s): the
      // ray's squared distance from the axis at t = U / d.y against the segment's radius.
      double u[4], uu[7], rr[7], f[7];
      for (int k = 0; k < 4; ++k) u[k] = seg.y[k];
      u[0] -= o.y;
      multiply(u, seg.degree, u, seg.degree, uu);
      multiply(seg.x.data(), seg.degree, seg.x.data(), seg.degree, rr);
      const double dy2 = d.y * d.y;
      for (int k = 0; k <= 2 * seg.degree; ++k)
        f[k] = axis.ha * uu[k] + (k <= seg.degree ? axis.hb * d.y * u[k] : 0) - dy2 * rr[k];
      f[0] += axis.hc * dy2;
      // (A little past the segment's ends, so that no crossing where two meet is lost.)
      const int n = polynomial_roots_between(f, 2 * seg.degree, -1e-9, 1 + 1e-9, roots);
      for (int k = 0; k < n; ++k) {
        double sk = roots[k];
        double tk = (seg.at(sk).y - o.y) / d.y;
        polish_lathe_root(seg, axis, o, d, tk, sk);
        keep.keep(tk);
      }
    } else {
      double u[4];
      for (int k = 0; k < 4; ++k) u[k] = seg.y[k];
      u[0] -= y_flat;
      const int n = polynomial_roots_between(u, seg.degree, -1e-9, 1 + 1e-9, roots);
      for (int k = 0; k < n; ++k) {
        const double radius = seg.at(roots[k]).x;
        if (axis.ha == 0) continue;
        const double disc = axis.hb * axis.hb - 4 * axis.ha * (axis.hc - radius * radius);
        if (disc < 0) continue;
        const double q = -0.5 * (axis.hb + std::copysign(std::sqrt(disc), axis.hb));
        for (double tk : {q / axis.ha, q != 0 ? (axis.hc - radius * radius) / q : q / axis.ha}) {
          double sk = roots[k];
          polish_lathe_root(seg, axis, o, d, tk, sk);
          keep.keep(tk);
        }
      }
    }
  }
  return keep.count();
}

bool lathe_inside(const LatheShape& s, Vec3 q) {
  return s.curve.inside(std::sqrt(q.x * q.x + q.z * q.z), q.y);
}

Vec3 lathe_normal(const LatheShape& s, Vec3 q, double* distance) {
  const double r = std::sqrt(q.x * q.x + q.z * q.z);
  Curve::Nearest near = s.curve.nearest(r, q.y);
  // A spline can swing past the axis between its points: that part is turned about the axis
  // too, where it is the curve's mirror image.
  bool mirrored = false;
  if (s.curve.lo.x < 0) {
    const Curve::Nearest mirror = s.curve.nearest(-r, q.y);
    if (mirror.distance < near.distance) {
      near = mirror;
      mirrored = true;
    }
  }
  Point2 m = s.curve.outward_normal(near);
  if (mirrored) m.x = -m.x;
  *distance = near.distance;
  if (r == 0) return {0, m.y != 0 ? m.y : 1, 0};
  return {m.x * q.x / r, m.y, m.x * q.z / r};
}

void lathe_box(const LatheShape& s, Vec3& lo, Vec3& hi) {
  const double r = std::max(std::abs(s.curve.lo.x), std::abs(s.curve.hi.x));
  lo = {-r, s.curve.lo.y, -r};
  hi = {r, s.curve.hi.y, r};
}

// ---------------------------------------------------------------------------------------
// Surface of revolution.

double SorShape::Piece::radius2_at(double y) const {
  const double u = y - y0;
  return ((c[3] * u + c[2]) * u + c[1]) * u + c[0];
}

double SorShape::Piece::slope_at(double y) const {
  const double u = y - y0;
  return (3 * c[3] * u + 2 * c[2]) * u + c[1];
}

SorShape SorShape::from_points(const std::vector<Point2>& p, bool open) {
  SorShape s;
  s.open = open;
  for (std::size_t i = 0; i + 3 < p.size(); ++i) {
    Piece piece;
    piece.y0 = p[i + 1].y;
    piece.y1 = p[i + 2].y;
    const double h = piece.y1 - piece.y0;
    const double f0 = p[i + 1].x * p[i + 1].x, f1 = p[i + 2].x * p[i + 2].x;
    const double m0 = 2 * p[i + 1].x * (p[i + 2].x - p[i].x) / (p[i + 2].y - p[i].y);
    const double m1 = 2 * p[i + 2].x * (p[i + 3].x - p[i + 1].x) / (p[i + 3].y - p[i + 1].y);
    // The cubic in u = y - y0 with values f0, f1 and slopes m0, m1 at u = 0 and h.
    const double chord = (f1 - f0) / h;
    piece.c = {f0, m0, (3 * chord - 2 * m0 - m1) / h, (m0 + m1 - 2 * chord) / (h * h)};
    double largest = std::max(f0, f1);
    const double slope[3] = {piece.c[1], 2 * piece.c[2], 3 * piece.c[3]};
    double u[2];
    const int n = polynomial_roots_between(slope, 2, 0, h, u);
    for (int k = 0; k < n; ++k) largest = std::max(largest, piece.radius2_at(piece.y0 + u[k]));
    piece.radius = std::sqrt(std::max(largest, 0.0));
    s.radius = std::max(s.radius, piece.radius);
    s.pieces.push_back(piece);
  }
  s.base_radius2 = std::max(0.0, s.pieces.front().c[0]);
  s.cap_radius2 = std::max(0.0, s.pieces.back().radius2_at(s.pieces.back().y1));
  return s;
}

const SorShape::Piece& SorShape::piece_at(double y) const {
  const auto it = std::upper_bound(pieces.begin(), pieces.end(), y,
                                   [](double v, const Piece& p) { return v < p.y1; });
  return it == pieces.end() ? pieces.back() : *it;
}

int sor_roots(const SorShape& s, Vec3 o, Vec3 d, double tmin, double tmax, double* t, int max) {
  NearestRoots keep(t, max, tmin, tmax);
  const AxisDistance axis(o, d);
  double c0, c1;
  if (!axis.chord(s.radius * (1 + 1e-9), c0, c1)) return 0;
  if (!s.open) {
    cap_crossing(s.pieces.front().y0, o, d, keep,
                 [&](double x, double z) { return x * x + z * z < s.base_radius2; });
    cap_crossing(s.pieces.back().y1, o, d, keep,
                 [&](double x, double z) { return x * x + z * z < s.cap_radius2; });
  }
  for (const SorShape::Piece& piece : s.pieces) {
    // Where the ray is within the piece's heights and its radius, both widened a little:
    // the roots of a cylindrical piece lie on the chord's ends, and those at the heights
    // where two pieces meet on the ends of both intervals, where rounding could lose them.
    double t0, t1;
    if (!axis.chord(piece.radius * (1 + 1e-9), t0, t1)) continue;
    const double margin = 1e-9 * (piece.y1 - piece.y0);
    if (d.y != 0) {
      double a = (piece.y0 - margin - o.y) / d.y, b = (piece.y1 + margin - o.y) / d.y;
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
    } else if (o.y < piece.y0 || o.y > piece.y1) {
      continue;
    }
    if (!(t0 <= t1) || !std::isfinite(t0) || !std::isfinite(t1)) continue;
    // From the chord's start: radius^2 of the piece at the ray's height against the ray's
    // squared distance from the axis, a cubic in x = t - t0.
    const Vec3 p = o + d * t0;
    const AxisDistance from(p, d);
    const double w = p.y - piece.y0, k = d.y;
    const std::array<double, 4>& c = piece.c;
    const double g[4] = {
        c[0] + w * (c[1] + w * (c[2] + w * c[3])) - from.hc,
        k * (c[1] + w * (2 * c[2] + 3 * c[3] * w)) - from.hb,
        k * k * (c[2] + 3 * c[3] * w) - from.ha,
        k * k * k * c[3],
    };
    double roots[3];
    const int n = polynomial_roots_between(g, 3, 0, t1 - t0, roots);
    for (int i = 0; i < n; ++i) keep.keep(t0 + roots[i]);
  }
  return keep.count();
}

bool sor_inside(const SorShape& s, Vec3 q) {
  if (!(q.y > s.pieces.front().y0 && q.y < s.pieces.back().y1)) return false;
  return q.x * q.x + q.z * q.z < s.piece_at(q.y).radius2_at(q.y);
}

Vec3 sor_normal(const SorShape& s, Vec3 q, double* distance) {
  const double y0 = s.pieces.front().y0, y1 = s.pieces.back().y1;
  const double r2 = q.x * q.x + q.z * q.z;
  // The side: the residual of radius^2 - f(y) over its gradient, and how far q is beyond
  // the heights.
  const double y = std::clamp(q.y, y0, y1);
  const SorShape::Piece& piece = s.piece_at(y);
  Vec3 n(2 * q.x, -piece.slope_at(y), 2 * q.z);
  const double slope = length(n);
  double best = slope > 0 ? std::abs(r2 - piece.radius2_at(y)) / slope : kHuge;
  best = std::hypot(best, q.y - y);
  if (!(slope > 0)) n = {0, 1, 0};
  if (!s.open) {
    if (std::abs(q.y - y0) < best && r2 <= s.base_radius2) {
      best = std::abs(q.y - y0);
      n = {0, -1, 0};
    }
    if (std::abs(q.y - y1) < best && r2 <= s.cap_radius2) {
      best = std::abs(q.y - y1);
      n = {0, 1, 0};
    }
  }
  *distance = best;
  return n;
}

void sor_box(const SorShape& s, Vec3& lo, Vec3& hi) {
  lo = {-s.radius, s.pieces.front().y0, -s.radius};
  hi = {s.radius, s.pieces.back().y1, s.radius};
}

// ---------------------------------------------------------------------------------------
// Superellipsoid.

namespace {

// |x|^p, with 0^p = 0 for every p (the cusps of p < 0 have no area).
double power(double x, double p) {
  x = std::abs(x);
  return x > 0 ? std::pow(x, p) : 0;
}

}  // namespace

double superellipsoid_value(double e, double n, Vec3 q) {
  const double s = power(q.x, 2 / e) + power(q.y, 2 / e);
  return power(s, e / n) + power(q.z, 2 / n) - 1;
}

int superellipsoid_roots(double e, double n, Vec3 o, Vec3 d, double tmin, double tmax, double* t,
                         int max) {
  NearestRoots keep(t, max, tmin, tmax);
  // The chord through the cube (a little larger, so the faces of a box-like one are in it).
  const double bound = 1 + 1e-9;
  double t0 = -kHuge, t1 = kHuge;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0) {
      if (std::abs(o[i]) > bound) return 0;
      continue;
    }
    double a = (-bound - o[i]) / d[i], b = (bound - o[i]) / d[i];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  if (!(t0 < t1)) return 0;
  t0 = std::max(t0, tmin);
  t1 = std::min(t1, tmax);
  if (!(t0 < t1)) return 0;
  auto f = [&](double x) { return superellipsoid_value(e, n, o + d * x); };
  if (e <= 2 && n <= 2) {
    // Convex: the function has a single minimum along the ray. A golden-section search for a
    // point inside brackets both crossings, which are then bisected; no crossing is missed,
    // however close to the surface the ray passes.
    const double fa = f(t0), fb = f(t1);
    double m = fa < 0 ? t0 : fb < 0 ? t1 : kHuge;
    constexpr double kRatio = 0.6180339887498949;
    double a = t0, b = t1;
    double c = b - kRatio * (b - a), dd = a + kRatio * (b - a);
    double fc = f(c), fd = f(dd);
    for (int i = 0; i < 200 && m == kHuge && b - a > 0; ++i) {
      if (fc < 0) {
        m = c;
      } else if (fd < 0) {
        m = dd;
      } else if (fc < fd) {
        b = dd;
        dd = c;
        fd = fc;
        c = b - kRatio * (b - a);
        fc = f(c);
      } else {
        a = c;
        c = dd;
        fc = fd;
        dd = a + kRatio * (b - a);
        fd = f(dd);
      }
      if (!(c > a && dd < b)) break;  // the interval cannot shrink further
    }
    if (m == kHuge) return 0;
    const double fm = f(m);
    if (fa > 0) keep.keep(bisect_root(f, t0, m, fa, 0));
    if (fb > 0) keep.keep(bisect_root(f, m, t1, fm, 0));
    return keep.count();
  }
  // Otherwise the function is smooth between the coordinate planes: split the chord where it
  // crosses them, then sample each piece and bisect every change of sign.
  double edges[5];
  int ne = 0;
  edges[ne++] = t0;
  for (int i = 0; i < 3; ++i) {
    const double x = d[i] != 0 ? -o[i] / d[i] : t0;
    if (x > t0 && x < t1) edges[ne++] = x;
  }
  edges[ne++] = t1;
  std::sort(edges, edges + ne);
  constexpr int kSamples = 24;
  for (int p = 0; p + 1 < ne; ++p) {
    const double a = edges[p], b = edges[p + 1];
    double prev_x = a, prev_f = f(a);
    if (prev_f == 0) keep.keep(a);
    for (int k = 1; k <= kSamples; ++k) {
      const double x = k == kSamples ? b : a + (b - a) * k / kSamples;
      const double fx = f(x);
      if (fx == 0) {
        keep.keep(x);
      } else if (prev_f != 0 && (fx < 0) != (prev_f < 0)) {
        keep.keep(bisect_root(f, prev_x, x, prev_f, 0));
      }
      prev_x = x;
      prev_f = fx;
    }
  }
  return keep.count();
}

Vec3 superellipsoid_normal(double e, double n, Vec3 q, double* distance) {
  const double s = power(q.x, 2 / e) + power(q.y, 2 / e);
  // The gradient of the implicit function, its common factor 2 / n taken out.
  const double outer = s > 0 ? std::pow(s, e / n - 1) : 0;
  auto sign = [](double v) { return v < 0 ? -1.0 : 1.0; };
  Vec3 g(outer * power(q.x, 2 / e - 1) * sign(q.x), outer * power(q.y, 2 / e - 1) * sign(q.y),
         power(q.z, 2 / n - 1) * sign(q.z));
  if (!std::isfinite(g.x) || !std::isfinite(g.y) || !std::isfinite(g.z) || length(g) == 0) {
    // A cusp or a pole: the axis q is furthest along.
    const Vec3 a = vabs(q);
    g = a.z >= a.x && a.z >= a.y ? Vec3(0, 0, sign(q.z))
        : a.x >= a.y             ? Vec3(sign(q.x), 0, 0)
                                 : Vec3(0, sign(q.y), 0);
    *distance = std::abs(superellipsoid_value(e, n, q));
    return g;
  }
  *distance = std::abs(superellipsoid_value(e, n, q)) / (length(g) * 2 / n);
  return g;
}

}  // namespace dispatcher::builtin
