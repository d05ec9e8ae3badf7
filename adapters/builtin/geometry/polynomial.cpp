#include "adapters/builtin/geometry/polynomial.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace dispatcher::builtin {

Polynomial Polynomial::from_pov(int order, const std::vector<double>& coefficients) {
  Polynomial p;
  p.order = order;
  std::size_t n = 0;
  for (int i = order; i >= 0; --i)
    for (int j = order - i; j >= 0; --j)
      for (int k = order - i - j; k >= 0; --k, ++n)
        if (n < coefficients.size() && coefficients[n] != 0)
          p.terms.push_back({coefficients[n], static_cast<std::uint8_t>(i),
                             static_cast<std::uint8_t>(j), static_cast<std::uint8_t>(k)});
  return p;
}

namespace {

// Powers 0..kMaxPolyOrder of each coordinate.
struct Powers {
  std::array<double, kMaxPolyOrder + 1> x, y, z;
  explicit Powers(Vec3 p) {
    x[0] = y[0] = z[0] = 1;
    for (int n = 1; n <= kMaxPolyOrder; ++n) {
      x[n] = x[n - 1] * p.x;
      y[n] = y[n - 1] * p.y;
      z[n] = z[n - 1] * p.z;
    }
  }
};

using Univariate = std::array<double, kMaxRootDegree + 1>;  // coefficient of t^n at [n]

double horner(const Univariate& a, int degree, double t) {
  double v = a[static_cast<std::size_t>(degree)];
  for (int n = degree - 1; n >= 0; --n) v = v * t + a[static_cast<std::size_t>(n)];
  return v;
}

// Roots of a (degree `degree`, a[degree] != 0) in [lo, hi], ascending.
int roots_in(const Univariate& a, int degree, double lo, double hi, double* out) {
  if (degree == 1) {
    const double t = -a[0] / a[1];
    if (t >= lo && t <= hi) {
      out[0] = t;
      return 1;
    }
    return 0;
  }
  // The polynomial is monotonic between the roots of its derivative.
  Univariate da{};
  for (int n = 1; n <= degree; ++n)
    da[static_cast<std::size_t>(n - 1)] = n * a[static_cast<std::size_t>(n)];
  double edges[kMaxRootDegree + 1];
  int ne = 0;
  edges[ne++] = lo;
  ne += roots_in(da, degree - 1, lo, hi, edges + ne);
  edges[ne++] = hi;
  auto f = [&](double t) { return horner(a, degree, t); };
  int n = 0;
  for (int e = 0; e + 1 < ne; ++e) {
    const double flo = f(edges[e]), fhi = f(edges[e + 1]);
    if (flo == 0) {
      if (n == 0 || out[n - 1] != edges[e]) out[n++] = edges[e];
      continue;
    }
    if ((flo < 0) == (fhi < 0)) continue;
    out[n++] = bisect_root(f, edges[e], edges[e + 1], flo, 0);
  }
  return n;
}

}  // namespace

double Polynomial::value(Vec3 p) const {
  const Powers w(p);
  double v = 0;
  for (const PolyTerm& t : terms) v += t.c * w.x[t.i] * w.y[t.j] * w.z[t.k];
  return v;
}

double Polynomial::magnitude(Vec3 p) const {
  const Powers w(vabs(p));
  double v = 0;
  for (const PolyTerm& t : terms) v += std::abs(t.c) * w.x[t.i] * w.y[t.j] * w.z[t.k];
  return v;
}

Vec3 Polynomial::gradient(Vec3 p) const {
  const Powers w(p);
  Vec3 g(0, 0, 0);
  for (const PolyTerm& t : terms) {
    if (t.i) g.x += t.c * t.i * w.x[t.i - 1] * w.y[t.j] * w.z[t.k];
    if (t.j) g.y += t.c * t.j * w.x[t.i] * w.y[t.j - 1] * w.z[t.k];
    if (t.k) g.z += t.c * t.k * w.x[t.i] * w.y[t.j] * w.z[t.k - 1];
  }
  return g;
}

int polynomial_roots(const Polynomial& p, Vec3 o, Vec3 d, double t[4]) {
  // (o + t d) per coordinate raised to each power, as polynomials in t.
  std::array<Univariate, kMaxPolyOrder + 1> px{}, py{}, pz{};
  px[0][0] = py[0][0] = pz[0][0] = 1;
  for (int n = 1; n <= p.order; ++n) {
    for (int m = n; m >= 0; --m) {
      const auto s = static_cast<std::size_t>(m);
      const auto prev = static_cast<std::size_t>(n - 1);
      px[n][s] = px[prev][s] * o.x + (m ? px[prev][s - 1] * d.x : 0);
      py[n][s] = py[prev][s] * o.y + (m ? py[prev][s - 1] * d.y : 0);
      pz[n][s] = pz[prev][s] * o.z + (m ? pz[prev][s - 1] * d.z : 0);
    }
  }
  Univariate a{};
  for (const PolyTerm& term : p.terms) {
    Univariate xy{};
    for (int u = 0; u <= term.i; ++u)
      for (int v = 0; v <= term.j; ++v) xy[u + v] += px[term.i][u] * py[term.j][v];
    for (int u = 0; u <= term.i + term.j; ++u)
      for (int v = 0; v <= term.k; ++v) a[u + v] += term.c * xy[u] * pz[term.k][v];
  }
  // Leading coefficients that vanish next to the others (a ray along an asymptote) lower
  // the degree.
  double scale = 0;
  for (double c : a) scale = std::max(scale, std::abs(c));
  if (scale == 0) return 0;
  int degree = p.order;
  while (degree > 0 && std::abs(a[degree]) <= 1e-13 * scale) --degree;
  if (degree == 0) return 0;
  // Every real root lies within Cauchy's bound.
  double bound = 0;
  for (int n = 0; n < degree; ++n) bound = std::max(bound, std::abs(a[n] / a[degree]));
  bound += 1;
  return roots_in(a, degree, -bound, bound, t);
}

int polynomial_roots_between(const double* a, int degree, double lo, double hi, double* out) {
  if (!(lo <= hi)) return 0;
  Univariate u{};
  for (int n = 0; n <= degree; ++n) u[static_cast<std::size_t>(n)] = a[n];
  // The size of each term over the interval; the negligible highest ones are dropped.
  const double m = std::max({std::abs(lo), std::abs(hi), 1e-300});
  double scale = 0, power = 1;
  std::array<double, kMaxRootDegree + 1> size{};
  for (int n = 0; n <= degree; ++n, power *= m) {
    size[static_cast<std::size_t>(n)] = std::abs(a[n]) * power;
    scale = std::max(scale, size[static_cast<std::size_t>(n)]);
  }
  if (scale == 0) return 0;
  while (degree > 0 && size[static_cast<std::size_t>(degree)] <= 1e-15 * scale) --degree;
  if (degree == 0) return 0;
  return roots_in(u, degree, lo, hi, out);
}

}  // namespace dispatcher::builtin
