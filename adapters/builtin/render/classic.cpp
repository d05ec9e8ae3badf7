#include "adapters/builtin/render/classic.h"

#include "adapters/builtin/render/media.h"
#include "adapters/builtin/render/sampling.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

namespace dispatcher::builtin {

namespace {

// POV-Ray's tolerances (configcore.h): hits nearer than kMinIsectDepth are ignored; shadow
// rays ignore what lies within kShadowTolerance of either end; nothing is hit beyond
// kMaxDistance. They are absolute lengths, made for scenes of a few units: in a scene smaller
// than a unit the tolerances shrink with it (else every shadow within a millimetre of its
// caster is lost), and in one larger than a unit the distance grows with it, so a scene
// renders the same at any scale while scenes of ordinary size keep POV-Ray's exact values.
constexpr double kMinIsectDepth = 1e-4;
constexpr double kShadowTolerance = 1e-3;
constexpr double kMaxDistance = 1e7;
constexpr double kEpsilon = 1e-10;
constexpr double kMissDepth = 2e10;  // how far away POV-Ray's fog puts what a ray misses

constexpr std::uint32_t kFirstRandomDimension = 4;  // 0-1 pixel position, 2-3 lens

double max_abs(Color c) { return std::max({std::abs(c.r), std::abs(c.g), std::abs(c.b)}); }
bool near_zero(Color c) {
  return std::abs(c.r) < kEpsilon && std::abs(c.g) < kEpsilon && std::abs(c.b) < kEpsilon;
}
Color pow_color(Color c, double e) {
  auto f = [&](double v) { return v > 0 ? std::pow(v, e) : v; };
  return {f(c.r), f(c.g), f(c.b)};
}

// The interiors a ray is in, innermost last (POV-Ray's ray interior list).
struct Interiors {
  static constexpr int kMax = 16;
  std::uint32_t v[kMax];
  int n = 0;
  bool empty() const { return n == 0; }
  std::uint32_t back() const { return v[n - 1]; }
  void append(std::uint32_t i) {
    if (n == kMax) {  // deeper nesting than any sane scene: forget the outermost
      std::copy(v + 1, v + kMax, v);
      --n;
    }
    v[n++] = i;
  }
  bool remove(std::uint32_t i) {
    for (int k = 0; k < n; ++k) {
      if (v[k] == i) {
        std::copy(v + k + 1, v + n, v + k);
        --n;
        return true;
      }
    }
    return false;
  }
  bool contains(std::uint32_t i) const { return std::find(v, v + n, i) != v + n; }
};

// Fresnel reflectance for unpolarised light (POV-Ray's ComputeFresnel), blending rmin..rmax.
Color fresnel(Color rmax, Color rmin, double cos_angle, double ior) {
  const double sqx = ior * ior + cos_angle * cos_angle - 1;
  if (sqx <= 0) return rmax;
  const double g = std::sqrt(sqx);
  double f = 0.5 * ((g - cos_angle) * (g - cos_angle)) / ((g + cos_angle) * (g + cos_angle));
  const double a = cos_angle * (g + cos_angle) - 1, b = cos_angle * (g - cos_angle) + 1;
  f *= 1 + (a * a) / (b * b);
  f = std::clamp(f, 0.0, 1.0);
  return rmax * f + rmin * (1 - f);
}

// POV-Ray's empirical metallic tint: between white and the pigment by an angle term.
void metallic(Color& c, double amount, Color pigment, double cos_angle) {
  if (amount == 0) return;
  const double x = std::abs(std::acos(std::clamp(cos_angle, -1.0, 1.0))) / (std::numbers::pi / 2);
  double f = 0.014567225 / ((x - 1.12) * (x - 1.12)) - 0.011612903;
  f = std::clamp(f, 0.0, 1.0);
  c *= Color(1) + (pigment - Color(1)) * (amount * (1 - f));
}

// POV-Ray's iridescence: a thin film of thickness T (varied by turbulence) shifts the phase
// of light arriving along `to_light` and leaving along `eye` by 2 pi T (|n.l| + |n.v|); each
// channel is scaled by 1 + amount * cos(phase / wavelength).
Color irid_tint(const Finish& fin, Color wavelength, Vec3 to_light, Vec3 eye, Vec3 n, Vec3 point) {
  double thickness = fin.irid_thickness;
  if (fin.irid_turbulence != 0) {
    const double noise = 2 * turbulence_value(point, 5, 0.5, 2) - 1;
    thickness *= 1 + noise * fin.irid_turbulence;
  }
  const double phase =
      2 * std::numbers::pi * thickness * (std::abs(dot(n, to_light)) + std::abs(dot(n, eye)));
  return Color(1 + fin.irid * std::cos(phase / wavelength.r),
               1 + fin.irid * std::cos(phase / wavelength.g),
               1 + fin.irid * std::cos(phase / wavelength.b));
}

class Tracer : public MediaTracer {
public:
  Tracer(const World& w, const PixelSampler& s, int max_level)
      : world_(w),
        sampler_(s),
        max_level_(max_level),
        adc_(w.adc_bailout()),
        min_depth_(kMinIsectDepth * std::min(1.0, w.extent())),
        shadow_tolerance_(kShadowTolerance * std::min(1.0, w.extent())),
        max_distance_(kMaxDistance * std::max(1.0, w.extent())) {}

  Color trace(const Ray& ray, const Interiors& interiors, double weight, int level, bool continued,
              std::uint8_t skip) {
    if (level >= max_level_ || weight < adc_) return Color(0);
    Hit hit;
    const int next_level = continued ? level : level + 1;
    if (!world_.intersect(ray, min_depth_, max_distance_, hit, skip))
      return atmospheric(ray, kMissDepth, interiors, world_.sky_raw(ray.d), next_level);
    Color c = shade(ray, hit, interiors, weight, next_level);
    // The media of the objects the ray is in, then the atmosphere's (POV-Ray's order).
    if (world_.has_media() && hollow(interiors))
      c = interior_media(ray, hit.t, interiors, c, next_level, false);
    return atmospheric(ray, hit.t, interiors, c, next_level);
  }

  double random() override { return sampler_.get(dimension_++); }
  Color light_at(const Light& light, Vec3 p) override;

private:
  // Fog and media are seen along a ray outside every object, or inside hollow ones only
  // (POV-Ray's hollow rays).
  bool hollow(const Interiors& interiors) const {
    for (int i = 0; i < interiors.n; ++i)
      if (!world_.interior(interiors.v[i]).hollow) return false;
    return true;
  }
  // `c` seen at `depth` along the ray through the atmosphere's media and the fogs.
  Color atmospheric(const Ray& ray, double depth, const Interiors& interiors, Color c, int level) {
    if ((!world_.has_fog() && world_.atmosphere().empty()) || !hollow(interiors)) return c;
    if (!world_.atmosphere().empty())
      c = through(world_.atmosphere(), ray, depth, c, interiors, level, false);
    return world_.has_fog() ? world_.fogged(ray, depth, c) : c;
  }
  // `c` seen at `depth` along the ray through the media of every interior it is in (a
  // shadow ray: their extinction only).
  Color interior_media(const Ray& ray, double depth, const Interiors& interiors, Color c, int level,
                       bool shadow) {
    std::vector<const MediaRecord*> media;
    for (int i = 0; i < interiors.n; ++i)
      for (const MediaRecord& m : world_.interior(interiors.v[i]).media) media.push_back(&m);
    return media.empty() ? c : through(media, ray, depth, c, interiors, level, shadow);
  }
  Color through(const std::vector<const MediaRecord*>& media, const Ray& ray, double depth, Color c,
                const Interiors& interiors, int level, bool shadow) {
    const Interiors* outer_interiors = media_interiors_;
    const int outer_level = media_level_;
    media_interiors_ = &interiors;
    media_level_ = level;
    c = through_media(media, ray, depth, c, shadow ? nullptr : &world_.lights(),
                      world_.color_space(), *this);
    media_interiors_ = outer_interiors;
    media_level_ = outer_level;
    return c;
  }
  // What a light's shadow ray meets of the atmosphere along `segment` over `length` (only
  // for lights with media_attenuation; POV-Ray's ComputeShadowMedia).
  void attenuate(const Light& light, const Ray& segment, double length, const Interiors& interiors,
                 Color& colour) {
    if (!light.media_attenuation || near_zero(colour)) return;
    if (!world_.atmosphere().empty())
      colour = through(world_.atmosphere(), segment, length, colour, interiors, 0, true);
    if (world_.has_fog() && hollow(interiors))
      colour = world_.fogged(segment, length, colour, true);
  }

  // `texture`: the texture to light (null: the leaf's own); a patterned one is the sum of its
  // entries lit, by their weights.
  Color shade(const Ray& ray, const Hit& hit, const Interiors& interiors, double weight, int level,
              const TextureRecord* texture = nullptr);
  // What a texture (all its layers, or its entries by weight) lets through of light crossing
  // it at hit point `h` along `d`.
  Color shadow_filter(const TextureRecord& t, const Hit& h, Vec3 d, double caustics) const;
  Color diffuse_light(const Ray& ray, const Hit& hit, Vec3 n, const RGBFT& pigment,
                      const Finish& finish, double att, int level, const Interiors& interiors);
  void shadow(const Light& light, Vec3 point, int level, const Interiors& interiors, Color& colour);
  void point_shadow(const Light& light, Vec3 from, Vec3 to, Interiors interiors, Color& colour);
  Color area_subset(const Light& light, Vec3 point, const Interiors& interiors,
                    const Color& incoming, int u1, int v1, int u2, int v2, int depth, Vec3 axis1,
                    Vec3 axis2, std::vector<Color>& grid, std::vector<char>& valid);
  Color reflect(const Ray& ray, const Hit& hit, Vec3 n, const Interiors& interiors, double weight,
                int level);
  bool refract(const Ray& ray, const Hit& hit, Vec3 n, const Interiors& interiors, double weight,
               int level, Color& out);
  double relative_ior(const Interiors& interiors, std::uint32_t interior) const;

  const World& world_;
  const PixelSampler& sampler_;
  int max_level_;
  double adc_;
  double min_depth_, shadow_tolerance_, max_distance_;  // POV-Ray's, for the scene's size
  std::uint32_t dimension_ = kFirstRandomDimension;
  // The viewing ray whose media are being integrated: the interiors its light_at shadow rays
  // start in, and its trace level.
  const Interiors* media_interiors_ = nullptr;
  int media_level_ = 0;
};

// POV-Ray's TestShadow from a media sample: the light's colour, attenuated and shadowed.
Color Tracer::light_at(const Light& light, Vec3 p) {
  Vec3 l = light.position - p;
  const double dist = length(l);
  if (dist == 0) return Color(0);
  Color colour = light.raw * light.attenuation(l / dist, dist);
  if (near_zero(colour)) return Color(0);
  shadow(light, p, media_level_, *media_interiors_, colour);
  return near_zero(colour) ? Color(0) : colour;
}

double Tracer::relative_ior(const Interiors& in, std::uint32_t interior) const {
  auto ior_of = [&](std::uint32_t i) { return world_.ior(i); };
  if (in.empty()) return ior_of(interior);
  if (in.contains(interior))
    return in.n == 1 ? 1 / ior_of(interior) : ior_of(in.back()) / ior_of(interior);
  return ior_of(interior) / ior_of(in.back());
}

// POV-Ray's lighted texture: each layer of the texture, from the top down while light still
// passes the ones above, adds its own lit colour through their filter, and keeps a reflection
// of its own; what passes every layer is refracted (by the top layer's normal).
Color Tracer::shade(const Ray& ray, const Hit& hit, const Interiors& interiors, double weight,
                    int level, const TextureRecord* texture) {
  const Primitive& leaf = *hit.primitive;
  // A ray meeting the surface from inside sees its interior_texture, if it has one.
  if (!texture) texture = &world_.texture_seen(leaf, dot(hit.normal, ray.d) > 0);
  if (!texture->map.empty()) {
    // POV-Ray lights each texture a texture_map blends and mixes the results.
    const TextureBlend b = world_.blend_of(*texture, leaf, hit.point);
    Color sum(0);
    for (int i = 0; i < b.count; ++i)
      sum += shade(ray, hit, interiors, weight * b.weight[i], level, b.texture[i]) * b.weight[i];
    return sum;
  }
  // The normal faces the ray (POV-Ray shades the side it sees).
  Vec3 raw = hit.normal;
  if (dot(raw, ray.d) > 0) raw = -raw;
  struct LayerReflection {
    Vec3 n;
    Color reflectivity;
    double weight, exponent;
    const Finish* finish;
  };
  std::array<LayerReflection, kMaxTextureLayers> reflections;
  std::size_t layers = 0;
  Color result(0), filter(1);
  double trans = 1;
  const TextureRecord* t = texture;
  const Vec3 top_n = world_.shading_normal(*t, leaf, hit.point, raw);
  for (; t && trans > adc_ && layers < reflections.size(); t = world_.below(*t)) {
    const Finish& fin = t->finish;
    const Vec3 n = layers == 0 ? top_n : world_.shading_normal(*t, leaf, hit.point, raw);
    const RGBFT pg = world_.pigment_of(*t, leaf, hit.point);
    const Color c = pg.rgb;

    // Reflectivity: the weight of the reflected ray and the colour it is mixed in with.
    const double cos_incidence = -dot(ray.d, n);
    double reflect_weight = weight * trans;
    Color reflectivity;
    if (!fin.fresnel_reflection) {
      reflect_weight *= std::max(fin.reflection.max(), fin.reflection_min.max());
      const double frac = std::abs(fin.reflection_falloff - 1) > kEpsilon
                              ? std::pow(1 - cos_incidence, fin.reflection_falloff)
                              : 1 - cos_incidence;
      if (std::abs(frac) < kEpsilon) {
        reflectivity = fin.reflection_min;
      } else if (std::abs(frac - 1) < kEpsilon) {
        reflectivity = fin.reflection;
      } else {
        reflectivity = fin.reflection * frac + fin.reflection_min * (1 - frac);
      }
    } else {
      reflectivity = fresnel(fin.reflection, fin.reflection_min, cos_incidence,
                             relative_ior(interiors, leaf.interior));
      reflect_weight *= reflectivity.max();
    }
    metallic(reflectivity, fin.reflect_metallic, c, cos_incidence);
    reflections[layers++] = {n, reflectivity, reflect_weight, fin.reflection_exponent, &fin};

    // A transparent layer shows less of its own colour.
    const double att = world_.legacy_opacity() ? 1 - (pg.filter * c.max() + pg.transmit)
                                               : 1 - pg.filter - pg.transmit;
    Color lit = c * fin.ambient * world_.ambient_light() * att + c * fin.emission * att;
    if (fin.diffuse != 0 || fin.diffuse_back != 0 || fin.specular != 0 || fin.phong != 0) {
      lit += diffuse_light(ray, hit, n, pg, fin, att, level, interiors);
    }
    result += lit * filter;

    filter *= c * pg.filter + Color(pg.transmit);
    if (fin.conserve_energy) {
      const Color keep = Color(1) - reflectivity;
      filter *= Color(std::min(keep.r, 1.0), std::min(keep.g, 1.0), std::min(keep.b, 1.0));
    }
    trans = std::min(1.0, std::abs(greyscale(filter)));
  }

  bool tir = false;
  if (trans > adc_) {
    Color refracted;
    tir = refract(ray, hit, top_n, interiors, weight * max_abs(filter), level, refracted);
    // Light from beyond a surface the ray leaves fades with the way it came inside.
    if (interiors.contains(leaf.interior))
      refracted *= world_.interior(leaf.interior).fade(hit.t, false);
    result += tir ? refracted : refracted * filter;
  }
  // After total internal reflection the layers reflecting by the top normal already have.
  for (std::size_t i = 0; i < layers; ++i) {
    const LayerReflection& l = reflections[i];
    if (l.reflectivity.is_black() || (tir && length(l.n - top_n) <= kEpsilon)) continue;
    Color r = reflect(ray, hit, l.n, interiors, l.weight, level);
    if (l.finish->irid > 0) {
      const Vec3 d = normalize(ray.d + l.n * (-2 * dot(ray.d, l.n)));
      r *= irid_tint(*l.finish, world_.irid_wavelength(), d, ray.d, l.n, hit.point);
    }
    result += l.reflectivity * (l.exponent != 1 ? pow_color(r, l.exponent) : r);
  }
  return result;
}

Color Tracer::diffuse_light(const Ray& ray, const Hit& hit, Vec3 n, const RGBFT& pg,
                            const Finish& fin, double att, int level, const Interiors& interiors) {
  Color total(0);
  const bool double_illuminate = hit.primitive->flags & kDoubleIlluminate;
  for (const Light& light : world_.lights()) {
    double dist;
    const Vec3 l = light.toward(hit.point, dist);
    if (dist == 0) continue;
    Color colour = light.raw * light.attenuation(l, std::max(dist, 0.0));
    if (near_zero(colour)) continue;  // outside a spotlight's cone
    bool backside = false;
    if (!double_illuminate && dot(n, l) < kEpsilon) {
      if (fin.diffuse_back == 0) continue;
      backside = true;
    }
    // The shadow ray starts with the interiors of the ray that reached the point (POV-Ray
    // copies that ray).
    if (!light.shadowless) shadow(light, hit.point, level, interiors, colour);
    if (near_zero(colour)) continue;
    Color tmp(0);
    const double diffuse = (backside ? fin.diffuse_back : fin.diffuse) * fin.brilliance_adjust;
    if (diffuse > 0) {
      const double cos_angle = dot(n, l);
      double intensity =
          fin.brilliance != 1 ? std::pow(std::abs(cos_angle), fin.brilliance) : std::abs(cos_angle);
      intensity *= diffuse * att;
      // POV-Ray draws a new random number for each; here it is the pixel sample's own.
      if (fin.crand > 0) intensity -= random() * fin.crand;
      tmp += pg.rgb * colour * intensity;
    }
    // Fill lights (shadowless) and light from behind give no highlights.
    if (!light.shadowless && !backside) {
      if (fin.phong > 0) {
        const Vec3 r = ray.d + n * (-2 * dot(ray.d, n));
        const double c = dot(r, l);
        if (c > 0 && (fin.phong_size < 60 || c > 0.0008)) {
          Color cs(1);
          metallic(cs, fin.metallic, pg.rgb, dot(n, l));
          tmp += colour * cs * (fin.phong * std::pow(c, fin.phong_size));
        }
      }
      if (fin.specular > 0) {
        const Vec3 h = (l - ray.d) * 0.5;
        const double hl = length(h);
        if (hl > 0) {
          const double c = dot(h, n) / hl;
          if (c > 0) {
            Color cs(1);
            metallic(cs, fin.metallic, pg.rgb, dot(h, l) / hl);
            tmp += colour * cs * (fin.specular * std::pow(c, 1 / fin.roughness));
          }
        }
      }
    }
    if (fin.irid > 0) tmp *= irid_tint(fin, world_.irid_wavelength(), l, ray.d, n, hit.point);
    total += tmp;
  }
  return total;
}

Color Tracer::shadow_filter(const TextureRecord& t, const Hit& h, Vec3 d, double caustics) const {
  if (!t.map.empty()) {
    const TextureBlend b = world_.blend_of(t, *h.primitive, h.point);
    Color f(0);
    for (int i = 0; i < b.count; ++i)
      f += shadow_filter(*b.texture[i], h, d, caustics) * b.weight[i];
    return f;
  }
  // Every layer filters the light (and fakes its caustics).
  double caustic = 1;
  if (caustics != 0) {
    Vec3 n = h.normal;
    if (dot(n, d) > 0) n = -n;
    caustic = 1 + std::pow(std::abs(dot(n, d)), caustics);
  }
  Color f(1);
  for (const TextureRecord* l = &t; l; l = world_.below(*l)) {
    const RGBFT pg = world_.pigment_of(*l, *h.primitive, h.point);
    f *= pg.rgb * pg.filter + Color(pg.transmit);
    if (caustics != 0) f *= caustic;
  }
  return f;
}

// POV-Ray's TracePointLightShadowRay: from the lit point towards the light, every surface in
// between multiplies the light by its transmitted colour; an opaque one ends it.
void Tracer::point_shadow(const Light& light, Vec3 from, Vec3 to, Interiors interiors,
                          Color& colour) {
  Vec3 d = to - from;
  const double dist = length(d);
  if (dist == 0) return;
  d = d / dist;
  const Ray ray{from, d};
  double last = 0;  // where the previous surface was: fading counts from there
  // Whether media or (for a light with media_attenuation) fogs dim the light on its way.
  const bool dimmed = world_.has_media() || (light.media_attenuation && world_.has_fog());
  auto cross = [&](const ShadowCrossing& x) {
    const Hit& h = x.hit();
    const TextureRecord& t = world_.texture_seen(*h.primitive, dot(h.normal, d) > 0);
    if (t.opaque) {
      colour = Color(0);
      return false;
    }
    const std::uint32_t interior = h.primitive->interior;
    const InteriorRecord& in = world_.interior(interior);
    Color f = shadow_filter(t, h, d, in.caustics);
    if (interiors.contains(interior)) f *= in.fade(h.t - last, true);
    const double start = last;
    Interiors before;  // the interiors of the stretch up to this surface
    if (dimmed) before = interiors;
    last = h.t;
    // Entering or leaving the object, for the fading at its far side.
    if (interiors.empty() || !interiors.remove(interior)) interiors.append(interior);
    if ((std::abs(f.r) + std::abs(f.g) + std::abs(f.b)) / 3 < adc_) {
      colour = Color(0);
      return true;  // POV-Ray goes on looking; the light stays black
    }
    colour *= f;
    // The media between the last surface and this one dim the light.
    if (dimmed) {
      const Ray segment{from + d * start, d};
      if (hollow(before)) colour = interior_media(segment, h.t - start, before, colour, 0, true);
      attenuate(light, segment, h.t - start, before, colour);
    }
    return true;
  };
  world_.shadow_hits(ray, shadow_tolerance_, dist - shadow_tolerance_, shadow_tolerance_, cross);
  if (dimmed && dist - last > shadow_tolerance_ && hollow(interiors))
    attenuate(light, Ray{from + d * last, d}, dist - last, interiors, colour);
}

void Tracer::shadow(const Light& light, Vec3 point, int level, const Interiors& interiors,
                    Color& colour) {
  if (level > max_level_) {
    colour = Color(0);
    return;
  }
  if (!light.area) {
    point_shadow(light, point, light.shadow_target(point), interiors, colour);
    return;
  }
  Vec3 axis1 = light.axis1, axis2 = light.axis2;
  if (light.orient) {
    // Turn the area light to face the point, keeping it square.
    const Vec3 l = normalize(light.position - point);
    const double len = length(axis1);
    const Vec3 up = std::abs(std::abs(l.z) - 1) < 0.01 ? Vec3(0, 1, 0) : Vec3(0, 0, 1);
    axis1 = normalize(cross(l, up)) * len;
    axis2 = normalize(cross(l, normalize(axis1))) * len;
  }
  std::vector<Color> grid(static_cast<std::size_t>(light.size1) * light.size2);
  std::vector<char> valid(grid.size(), 0);
  colour = area_subset(light, point, interiors, colour, 0, 0, light.size1 - 1, light.size2 - 1, 0,
                       axis1, axis2, grid, valid);
}

// POV-Ray's adaptive area light sampling: the four corners of a region of the light grid,
// subdivided while the level is below `adaptive` or neighbouring corners see different light.
Color Tracer::area_subset(const Light& light, Vec3 point, const Interiors& interiors,
                          const Color& incoming, int u1, int v1, int u2, int v2, int depth,
                          Vec3 axis1, Vec3 axis2, std::vector<Color>& grid,
                          std::vector<char>& valid) {
  Color corner[4];
  for (int i = 0; i < 4; ++i) {
    const int u = (i & 1) ? u2 : u1, v = (i & 2) ? v2 : v1;
    const std::size_t cell = static_cast<std::size_t>(u) * light.size2 + v;
    if (valid[cell]) {
      corner[i] = grid[cell];
      continue;
    }
    double ju = u, jv = v;
    if (light.jitter) {
      ju += random() - 0.5;
      jv += random() - 0.5;
    }
    Vec3 offset;
    if (light.circular) {
      ju = ju / (light.size1 - 1) - 0.5 + 0.001;
      jv = jv / (light.size2 - 1) - 0.5 + 0.001;
      const double scale = std::max(std::abs(ju), std::abs(jv)) / std::sqrt(ju * ju + jv * jv);
      offset = axis1 * (ju * scale) + axis2 * (jv * scale);
    } else {
      if (light.size1 > 1) offset = offset + axis1 * (ju / (light.size1 - 1) - 0.5);
      if (light.size2 > 1) offset = offset + axis2 * (jv / (light.size2 - 1) - 0.5);
    }
    Color c = incoming;
    point_shadow(light, point, light.position + offset, interiors, c);
    grid[cell] = c;
    valid[cell] = 1;
    corner[i] = c;
  }
  auto distance = [](Color a, Color b) {
    return std::abs(a.r - b.r) + std::abs(a.g - b.g) + std::abs(a.b - b.b);
  };
  if ((u2 - u1 > 1 || v2 - v1 > 1) &&
      (depth < light.adaptive || distance(corner[0], corner[1]) > 0.1 ||
       distance(corner[1], corner[3]) > 0.1 || distance(corner[3], corner[2]) > 0.1 ||
       distance(corner[2], corner[0]) > 0.1)) {
    const int ul = static_cast<int>(std::floor((u1 + u2) / 2.0)),
              uh = static_cast<int>(std::ceil((u1 + u2) / 2.0));
    const int vl = static_cast<int>(std::floor((v1 + v2) / 2.0)),
              vh = static_cast<int>(std::ceil((v1 + v2) / 2.0));
    corner[0] = area_subset(light, point, interiors, incoming, u1, v1, ul, vl, depth + 1, axis1,
                            axis2, grid, valid);
    corner[1] = area_subset(light, point, interiors, incoming, uh, v1, u2, vl, depth + 1, axis1,
                            axis2, grid, valid);
    corner[2] = area_subset(light, point, interiors, incoming, u1, vh, ul, v2, depth + 1, axis1,
                            axis2, grid, valid);
    corner[3] = area_subset(light, point, interiors, incoming, uh, vh, u2, v2, depth + 1, axis1,
                            axis2, grid, valid);
  }
  return (corner[0] + corner[1] + corner[2] + corner[3]) * 0.25;
}

// The mirror direction about the shading normal n; where a tilted normal would send it under
// the surface, POV-Ray's fix (ComputeReflection): a ray that also leaves n's side is mirrored
// about the true normal instead, one still on n's side is mirrored back through the surface.
Color Tracer::reflect(const Ray& ray, const Hit& hit, Vec3 n, const Interiors& interiors,
                      double weight, int level) {
  const Vec3 raw = dot(hit.normal, ray.d) > 0 ? -hit.normal : hit.normal;
  Vec3 d = ray.d + n * (-2 * dot(ray.d, n));
  if (const double under = dot(d, raw); under < 0) {
    d = dot(d, n) < 0 ? ray.d + raw * (-2 * dot(ray.d, raw)) : d + raw * (-2 * under);
  }
  return trace(Ray{hit.point, normalize(d)}, interiors, weight, level, false, kNoReflection);
}

// POV-Ray's ComputeRefraction: the ratio of iors from the interiors the ray leaves and
// enters; a ratio of 1 continues the ray (not a new trace level); otherwise Heckbert's
// refraction, or total internal reflection.
bool Tracer::refract(const Ray& ray, const Hit& hit, Vec3 n, const Interiors& interiors,
                     double weight, int level, Color& out) {
  const std::uint32_t interior = hit.primitive->interior;
  auto ior_of = [&](std::uint32_t i) { return world_.ior(i); };
  Interiors next = interiors;
  double ior;
  if (next.empty()) {
    next.append(interior);
    ior = 1 / ior_of(interior);
  } else if (interior == next.back()) {
    next.remove(interior);
    ior = next.empty() ? ior_of(interior) : ior_of(interior) / ior_of(next.back());
  } else if (next.remove(interior)) {
    ior = 1;  // leaving the overlap of two objects
  } else {
    ior = ior_of(next.back()) / ior_of(interior);
    next.append(interior);
  }
  if (std::abs(ior - 1) < kEpsilon) {
    out = trace(Ray{hit.point, ray.d}, next, weight, level, true, 0);
    return false;
  }
  const double c = -dot(ray.d, n);  // n faces the ray
  const double t = 1 + ior * ior * (c * c - 1);
  if (t < 0) {
    out = reflect(ray, hit, n, interiors, weight, level);
    return true;
  }
  const Vec3 d = ray.d * ior + n * (ior * c - std::sqrt(t));
  out = trace(Ray{hit.point, d}, next, weight, level, false, 0);
  return false;
}

}  // namespace

int classic_trace_level(const World& world) {
  return world.max_trace_level() > 0 ? world.max_trace_level() : 5;
}

Color classic_sample(const World& world, int x, int y, int sample, std::uint64_t seed,
                     int max_trace_level, bool as_written) {
  const PixelSampler sampler(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y),
                             static_cast<std::uint32_t>(sample), seed);
  // Sample 0 is the pixel's centre, POV-Ray's ray without anti-aliasing.
  const double fx = x + (sample == 0 ? 0.5 : sampler.get(0));
  const double fy = y + (sample == 0 ? 0.5 : sampler.get(1));
  const Camera& camera = world.camera();
  const Ray ray = camera.has_lens() ? camera.generate(fx, fy, sampler.get(2), sampler.get(3))
                                    : camera.generate(fx, fy, 0, 0);
  if (!Camera::covered(ray)) return Color(0);
  Interiors interiors;
  for (std::uint32_t i : world.camera_interiors()) interiors.append(i);
  Tracer tracer(world, sampler, max_trace_level);
  const Color c = tracer.trace(ray, interiors, 1.0, 0, false, kNoImage);
  if (as_written) {
    return {std::clamp(c.r, 0.0, 1.0), std::clamp(c.g, 0.0, 1.0), std::clamp(c.b, 0.0, 1.0)};
  }
  return world.output_linear(c);
}

}  // namespace dispatcher::builtin
