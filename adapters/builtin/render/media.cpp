#include "adapters/builtin/render/media.h"

#include "adapters/builtin/render/world.h"

#include <algorithm>
#include <cmath>

namespace dispatcher::builtin {

namespace {

constexpr double kEpsilon = 1e-10;
constexpr double kSmallTolerance = 1e-3;  // POV-Ray's SMALL_TOLERANCE
constexpr double kMaxDistance = 1e7;      // POV-Ray's MAX_DISTANCE

Color exp_of(Color c) { return {std::exp(c.r), std::exp(c.g), std::exp(c.b)}; }
double distance(Color a, Color b) {
  return std::abs(a.r - b.r) + std::abs(a.g - b.g) + std::abs(a.b - b.b);
}

// A stretch of the ray a light reaches (or none does), and the sampling intervals cut from
// them with the sums of their samples.
struct LitInterval {
  bool lit;
  double s0, s1;
};
struct Interval {
  bool lit = false;
  double s0 = 0, s1 = 0, ds = 0;
  Color te, te2, od;  // emitted light, its square, optical depth: sums over the samples
  int samples = 0;
};
struct LitLight {
  const Light* light;
  double s0, s1;
};

// Where the ray is inside a spotlight's falloff cone (POV-Ray's ComputeSpotLightInterval):
// the cone's quadric met by the ray, the half behind the light left out.
bool spot_interval(const Ray& ray, const Light& light, double& d1, double& d2) {
  const double m = 1 / (light.cos_falloff * light.cos_falloff);
  const Vec3 v = ray.o - light.position;
  const double k1 = dot(ray.d, light.direction), k2 = dot(v, light.direction);
  const double l = length(v);
  const bool inside = l > kEpsilon && k2 / l >= light.cos_falloff;
  if (k1 <= 0 && k2 < 0) return false;
  const double k3 = dot(v, ray.d), k4 = dot(v, v);
  const double a = 1 - k1 * k1 * m, b = k3 - k1 * k2 * m, c = k4 - k2 * k2 * m;
  if (a == 0) {
    if (!inside) return false;
    d1 = 0;
    d2 = -c / b;
    return true;
  }
  const double disc = b * b - a * c;
  if (disc > kEpsilon) {
    const double s = std::sqrt(disc);
    double t1 = (-b + s) / a, t2 = (-b - s) / a;
    if (t1 > t2) std::swap(t1, t2);
    const double l1 = k2 + t1 * k1, l2 = k2 + t2 * k1;
    if (l1 <= 0 && l2 <= 0) return false;
    if (l1 <= 0) {
      if (inside) {
        t1 = 0;
        t2 = t2 > 0 ? t2 : kMaxDistance;
      } else {
        t1 = t2;
        t2 = kMaxDistance;
      }
    } else if (l2 <= 0) {
      if (inside) {
        t2 = t1;
        t1 = 0;
      } else {
        t2 = kMaxDistance;
      }
    }
    d1 = t1;
    d2 = t2;
    return true;
  }
  if (disc > -kEpsilon) {
    d1 = inside ? 0 : -b / a;
    d2 = inside ? -b / a : kMaxDistance;
    return true;
  }
  return false;
}

// POV-Ray's phase functions, averaged over the media (alpha: the cosine between the viewing
// ray and the direction to the light).
double phase(const std::vector<const MediaRecord*>& media, double alpha) {
  double k = 0;
  for (const MediaRecord* m : media) {
    switch (m->spec.scattering_type) {
      case 2:
        k += 0.576655375 * (1 + 9 * std::pow(0.5 * (1 + alpha), 8.0));
        break;
      case 3:
        k += 0.495714547 * (1 + 50 * std::pow(0.5 * (1 + alpha), 32.0));
        break;
      case 4:
        k += 0.799372013 * (1 + alpha * alpha);
        break;
      case 5: {
        const double g = m->spec.eccentricity;
        k += (1 - g * g) / std::pow(1 + g * g - 2 * g * alpha, 1.5);
        break;
      }
      default:
        k += 1;
    }
  }
  return k / static_cast<double>(media.size());
}

class Integration {
public:
  Integration(const std::vector<const MediaRecord*>& media, const Ray& ray,
              const std::vector<LitLight>& lit, bool shadow, const ColorSpace& space,
              MediaTracer& tracer)
      : media_(media), ray_(ray), lit_(lit), shadow_(shadow), space_(space), tracer_(tracer) {
    for (const MediaRecord* m : media)
      use_scattering_ = use_scattering_ || !m->spec.scattering.is_black();
  }

  // One sample at fraction d of interval `in` (POV-Ray's ComputeOneMediaSample): the light
  // emitted and scattered there over the interval's length, and its optical depth. Method 3
  // attenuates later; the others within the interval here, and add to its sums.
  void sample(Interval& in, double d, Color& emitted, Color& depth, bool adaptive) {
    const double along = d * in.ds, t = in.s0 + along;
    const Vec3 p = ray_.o + ray_.d * t;
    Color extinction, emission, scattering;
    for (const MediaRecord* m : media_) {
      const Color density = m->density(p, space_);
      extinction += density * m->extinction;
      if (!shadow_) {
        emission += density * m->spec.emission;
        scattering += density * m->spec.scattering;
      }
    }
    depth = extinction * in.ds;
    if (!adaptive) in.od += depth;
    if (!shadow_ && use_scattering_ && in.lit) {
      for (const LitLight& l : lit_) {
        if (t < l.s0 || t > l.s1) continue;
        const Color c = tracer_.light_at(*l.light, p);
        if (c.is_black()) continue;
        const double alpha = dot(normalize(l.light->position - p), ray_.d);
        emission += scattering * c * phase(media_, alpha);
      }
    }
    emitted = adaptive ? emission * in.ds : emission * exp_of(extinction * -along) * in.ds;
    if (!adaptive) {
      in.te += emitted;
      in.te2 += emitted * emitted;
    }
    ++in.samples;
  }

  // POV-Ray's ComputeMediaRegularSampling (methods 1 and 2, and constant media on shadow
  // rays): min samples per interval, then more while their variance is above the threshold.
  void regular(std::vector<Interval>& intervals, const MediaRecord& lead, bool one_sample) {
    Color c, od;
    for (Interval& in : intervals) {
      const int n = one_sample ? 1 : lead.spec.min_samples;
      for (int j = 0; j < n; ++j) {
        const double d = lead.spec.method == 2
                             ? (j + 0.5) / n + tracer_.random() * lead.spec.jitter / n
                             : tracer_.random();
        sample(in, d, c, od, false);
      }
    }
    if (shadow_ || lead.spec.max_samples <= lead.spec.min_samples) return;
    for (Interval& in : intervals) {
      auto variance_small = [&] {
        const double n = 1.0 / in.samples;
        const Color mean = in.te * n;
        const Color va = (in.te2 * n - mean * mean) * n;
        const double thr = lead.sample_threshold[static_cast<std::size_t>(in.samples - 1)];
        return va.r < thr && va.g < thr && va.b < thr;
      };
      if (in.samples >= lead.spec.max_samples) continue;
      while (!variance_small()) {
        sample(in, tracer_.random(), c, od, false);
        if (in.samples > lead.spec.max_samples) break;
      }
    }
  }

  // POV-Ray 3.7.0's ComputeMediaAdaptiveSampling (method 3): min / 2 + 1 (at least 2)
  // sub-intervals of 1 / (that + 1) of the interval from its start, each subdivided while its
  // ends differ by more than aa_threshold, down to aa_level; emission attenuated in order by
  // the optical depth before it. (The interval's last share is not sampled: POV-Ray's.)
  void adaptive(std::vector<Interval>& intervals, const MediaRecord& lead, double threshold) {
    const int count = std::max(2, lead.spec.min_samples / 2 + 1);
    const double dd = 1.0 / (count + 1), jitter = lead.spec.jitter, n = 1.0 / count;
    for (Interval& in : intervals) {
      Color c0, od0, c1, od1, result, od_result;
      double d0 = 0;
      sample(in, d0 + dd * jitter * (tracer_.random() - 0.5), c0, od0, true);
      in.te = in.od = Color(0);
      for (int j = 1; j <= count; ++j) {
        d0 += dd;
        sample(in, d0 + dd * jitter * (tracer_.random() - 0.5), c1, od1, true);
        recurse(in, d0 - dd, d0, result, c0, c1, od_result, od0, od1, lead.spec.aa_level - 1,
                jitter, threshold);
        in.te += result * exp_of(in.od * -n);
        in.od += od_result;
        c0 = c1;
        od0 = od1;
      }
      in.samples = count;
    }
  }

private:
  // POV-Ray's ComputeOneMediaSampleRecursive, with its weights of the ends and middle.
  void recurse(Interval& in, double d1, double d3, Color& result, Color c1, Color c3,
               Color& od_result, Color od1, Color od3, int depth, double jitter, double threshold) {
    const double d2 = 0.5 * (d1 + d3);
    Color c2, od2, r2, o2;
    sample(in, d2 + jitter * (d3 - d1) * (tracer_.random() - 0.5), c2, od2, true);
    if (depth <= 0) {
      result = (c1 + c2 + c3) * (1.0 / 3);
      od_result = (od1 + od2 + od3) * (1.0 / 3);
      return;
    }
    if (distance(c1, c2) > threshold) {
      recurse(in, d1, d2, r2, c1, c2, o2, od1, od2, depth - 1, jitter, threshold);
      result = r2 * 0.5;
      od_result = o2 * 0.5;
    } else {
      result = c1 * (1.0 / 3) + c2 * (1.0 / 6);
      od_result = od1 * (1.0 / 3) + od2 * (1.0 / 6);
    }
    if (distance(c2, c3) > threshold) {
      recurse(in, d2, d3, r2, c2, c3, o2, od2, od3, depth - 1, jitter, threshold);
      result += r2 * 0.5;
      od_result += o2 * 0.5;
    } else {
      result += c2 * (1.0 / 6) + c3 * (1.0 / 3);
      od_result += od2 * (1.0 / 6) + od3 * (1.0 / 3);
    }
  }

  const std::vector<const MediaRecord*>& media_;
  const Ray& ray_;
  const std::vector<LitLight>& lit_;
  bool shadow_;
  bool use_scattering_ = false;
  const ColorSpace& space_;
  MediaTracer& tracer_;
};

// The stretches of the segment [0, depth] that lights reach (POV-Ray's
// ComputeMediaLightInterval, which sorts the starts and the ends apart).
std::vector<LitInterval> lit_intervals(const std::vector<LitLight>& lit, double depth) {
  std::vector<LitInterval> out;
  if (lit.empty()) return {{false, 0, depth}};
  std::vector<double> s0, s1;
  for (const LitLight& l : lit) {
    s0.push_back(l.s0);
    s1.push_back(l.s1);
  }
  std::sort(s0.begin(), s0.end());
  std::sort(s1.begin(), s1.end());
  if (s0[0] > 0) out.push_back({false, 0, s0[0]});
  out.push_back({true, s0[0], s1[0]});
  for (std::size_t i = 1; i < lit.size(); ++i) {
    if (s0[i] > out.back().s1) {
      out.push_back({false, out.back().s1, s0[i]});
      out.push_back({true, s0[i], s1[i]});
    } else if (s1[i] > out.back().s1) {
      out.back().s1 = s1[i];
    }
  }
  if (out.back().s1 < depth) out.push_back({false, out.back().s1, depth});
  return out;
}

// POV-Ray's ComputeMediaSampleInterval: `intervals` equal intervals over one stretch (one
// for constant media that no light reaches), or shares of them by `ratio` over several.
std::vector<Interval> sample_intervals(const std::vector<LitInterval>& lit,
                                       const MediaRecord& lead) {
  std::vector<Interval> out;
  const std::size_t count = std::max<std::size_t>(lead.spec.intervals, lit.size());
  auto split = [&](const LitInterval& l, std::size_t n) {
    const double delta = (l.s1 - l.s0) / static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) {
      Interval in;
      in.lit = l.lit;
      in.s0 = l.s0 + delta * static_cast<double>(i);
      in.s1 = l.s0 + delta * static_cast<double>(i + 1);
      in.ds = delta;
      out.push_back(in);
    }
  };
  if (lit.size() == 1) {
    split(lit[0], !lit[0].lit && lead.constant() ? 1 : count);
    return out;
  }
  const double ratio = lead.spec.ratio;
  double sum = 0;
  for (const LitInterval& l : lit) sum += l.lit ? ratio : 1 - ratio;
  std::size_t remaining = count;
  for (std::size_t i = 0; i < lit.size(); ++i) {
    const double weight = lit[i].lit ? ratio : 1 - ratio;
    std::size_t n = static_cast<std::size_t>(weight / sum * static_cast<double>(count)) + 1;
    n = std::min(n, remaining - lit.size() + i + 1);
    split(lit[i], n);
    remaining -= n;
  }
  return out;
}

// The regularised lower incomplete gamma function P(a, x): its series below a + 1, else one
// less the continued fraction of the upper one (Lentz's method).
double lower_gamma(double a, double x) {
  if (x <= 0) return 0;
  const double log_front = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1) {
    double term = 1 / a, sum = term;
    for (int n = 1; n < 500 && std::abs(term) > std::abs(sum) * 1e-15; ++n) {
      term *= x / (a + n);
      sum += term;
    }
    return sum * std::exp(log_front);
  }
  constexpr double tiny = 1e-300;
  double b = x + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
  for (int n = 1; n < 500; ++n) {
    const double an = -n * (n - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    const double step = d * c;
    h *= step;
    if (std::abs(step - 1) < 1e-15) break;
  }
  return 1 - std::exp(log_front) * h;
}

}  // namespace

double chi_square_inverse(double dof, double p) {
  // Q(dof / 2, x / 2) = p, Q falling in x: bisection on a bracket grown until it holds p.
  auto upper = [&](double x) { return 1 - lower_gamma(dof / 2, x / 2); };
  double lo = 0, hi = std::max(1.0, dof);
  while (upper(hi) > p && hi < 1e6) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (upper(mid) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

MediaRecord::MediaRecord(const MediaSpec& s, const Transform& place) : spec(s) {
  for (Pigment& d : spec.density) {
    d.transform = place * d.transform;
    to_pattern.push_back(d.transform.inv);
  }
  extinction = spec.absorption + spec.scattering * spec.extinction;
  // POV-Ray's thresholds for its confidence test of the variance.
  const int most = std::max(1, spec.max_samples);
  sample_threshold.assign(static_cast<std::size_t>(most), 0);
  if (most > 1) {
    double t = chi_square_inverse(most - 1, spec.confidence);
    t = t > 0 ? spec.variance / t : spec.variance * kEpsilon;
    for (int i = 0; i < most; ++i)
      sample_threshold[static_cast<std::size_t>(i)] =
          t * chi_square_inverse(i + 1, spec.confidence);
  }
}

Color MediaRecord::density(Vec3 p, const ColorSpace& space) const {
  Color c(1);
  for (std::size_t i = spec.density.size(); i-- > 0;)
    c *= evaluate_pigment(spec.density[i], to_pattern[i].point(p), space).rgb;
  return c;
}

Color through_media(const std::vector<const MediaRecord*>& media, const Ray& ray, double depth,
                    Color colour, const std::vector<Light>* lights, const ColorSpace& space,
                    MediaTracer& tracer) {
  const bool shadow = lights == nullptr;
  const MediaRecord* lead = media.front();  // the one with the most intervals sets the sampling
  double threshold = lead->spec.aa_threshold;
  bool use_extinction = false, all_constant = shadow;
  for (const MediaRecord* m : media) {
    if (m->spec.intervals > lead->spec.intervals) lead = m;
    threshold = std::min(threshold, m->spec.aa_threshold);
    use_extinction = use_extinction || !m->extinction.is_black();
    for (const Pigment& d : m->spec.density) all_constant = all_constant && d.is_solid();
  }
  if (shadow && !use_extinction) return colour;

  std::vector<LitLight> lit;
  if (!shadow) {
    for (const Light& l : *lights) {
      // Shadowless lights are POV-Ray's fill lights, which media do not see.
      if (!l.media_interaction || l.shadowless) continue;
      double t1 = 0, t2 = depth;
      if (l.spotlight && !(spot_interval(ray, l, t1, t2) && t1 < depth && t2 > kSmallTolerance))
        continue;
      lit.push_back({&l, std::max(t1, 0.0), std::min(t2, depth)});
    }
  }
  std::vector<Interval> intervals = sample_intervals(lit_intervals(lit, depth), *lead);
  if (intervals.front().s0 > 0) {
    Interval first;
    first.s1 = first.ds = intervals.front().s0;
    intervals.insert(intervals.begin(), first);
  }
  if (intervals.back().s1 < depth) {
    Interval last;
    last.s0 = intervals.back().s1;
    last.s1 = depth;
    last.ds = depth - last.s0;
    intervals.push_back(last);
  }

  Integration integration(media, ray, lit, shadow, space, tracer);
  if (lead->spec.method == 3 && !all_constant) {
    integration.adaptive(intervals, *lead, threshold);
  } else {
    integration.regular(intervals, *lead, all_constant);
  }

  Color od, te;
  for (const Interval& in : intervals) {
    const double n = 1.0 / in.samples;
    te += in.te * n * exp_of(od * -1);
    od += in.od * n;
  }
  return colour * exp_of(od * -1) + te;
}

}  // namespace dispatcher::builtin
