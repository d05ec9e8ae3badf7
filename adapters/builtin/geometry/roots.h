// The nearest crossings of a ray with a shape that may have more of them than a leaf returns
// (kMaxLeafRoots): kept in ascending order, the farthest dropped first.
#pragma once

namespace dispatcher::builtin {

class NearestRoots {
public:
  NearestRoots(double* out, int max, double tmin, double tmax)
      : t_(out), max_(max), tmin_(tmin), tmax_(tmax) {}
  // Keeps s when it is in (tmin, tmax) and nearer than the farthest one kept.
  void keep(double s) {
    if (!(s > tmin_ && s < tmax_)) return;
    if (n_ == max_ && !(s < t_[n_ - 1])) return;
    int i = n_ < max_ ? n_++ : n_ - 1;
    for (; i > 0 && t_[i - 1] > s; --i) t_[i] = t_[i - 1];
    t_[i] = s;
  }
  int count() const { return n_; }

private:
  double* t_;
  int max_, n_ = 0;
  double tmin_, tmax_;
};

}  // namespace dispatcher::builtin
