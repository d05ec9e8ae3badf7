// A plane curve made of POV-Ray's spline segments (the outline of a prism, the profile of a
// lathe): each segment a polynomial of degree 1 to 3 in s on [0, 1]. The curve answers what
// the shapes built on it ask: which side of it a point is on (the even-odd rule along +x),
// where it crosses a line, and which of its points is nearest to a point.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace dispatcher::builtin {

enum class SplineType : std::uint8_t { Linear, Quadratic, Cubic, Bezier };

// How many of the spline's points one segment is made from: 2, 3, 4 and 4.
int spline_span(SplineType type);

struct Point2 {
  double x = 0, y = 0;
};

struct CurveSegment {
  // x(s) = x[0] + x[1] s + x[2] s^2 + x[3] s^3, and y(s) likewise.
  std::array<double, 4> x{}, y{};
  int degree = 1;
  Point2 start, end;  // the points at s = 0 and 1, exactly as the spline gives them
  Point2 lo, hi;      // its bounds
  Point2 at(double s) const;
  Point2 tangent(double s) const;
};

// The segment made from the spline's points p[0 .. spline_span(type) - 1], as POV-Ray
// interpolates them: a linear one joins p[0] and p[1]; a quadratic one runs from p[1] to p[2],
// leaving p[1] along p[2] - p[0]; a cubic one (Catmull-Rom) runs from p[1] to p[2], its
// slopes at the ends set by p[0] and p[3]; a Bezier one runs from p[0] to p[3] with p[1] and
// p[2] its control points.
CurveSegment spline_segment(SplineType type, const Point2* p);

struct Curve {
  std::vector<CurveSegment> segments;
  Point2 lo{1e300, 1e300}, hi{-1e300, -1e300};
  void add(const CurveSegment& s);

  // Whether (x, y) is inside: the ray from it towards +x crosses the curve an odd number of
  // times (for closed curves, the even-odd rule; for open ones, POV-Ray's lathe's rule).
  bool inside(double x, double y) const;

  // The parameters s in [0, 1] of each segment where it meets the line a x + b y + c = 0;
  // calls f(segment index, s) for each.
  template <class F>
  void line_crossings(double a, double b, double c, const F& f) const {
    double s[3];
    for (std::size_t i = 0; i < segments.size(); ++i) {
      const int n = segment_line_crossings(segments[i], a, b, c, s);
      for (int k = 0; k < n; ++k) f(i, s[k]);
    }
  }

  struct Nearest {
    std::size_t segment = 0;
    double s = 0, distance = 1e300;
  };
  // The point of the curve nearest to (x, y).
  Nearest nearest(double x, double y) const;
  // The unit normal at that point, on the side away from the inside.
  Point2 outward_normal(const Nearest& at) const;

  static int segment_line_crossings(const CurveSegment& seg, double a, double b, double c,
                                    double s[3]);
};

}  // namespace dispatcher::builtin
