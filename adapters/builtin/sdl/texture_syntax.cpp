// Texture syntax: pigment (colours, checker, gradient with color_map, image_map), finish,
// texture, interior.
#include "adapters/builtin/render/height_image.h"
#include "adapters/builtin/render/image_map.h"
#include "adapters/builtin/sdl/keywords.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/builtin/sdl/parser_internal.h"
#include "adapters/engine.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>

namespace dispatcher::builtin {

using namespace parser_internal;

namespace {
Pigment solid(Color c, double filter = 0, double transmit = 0) {
  Pigment p;
  p.rgb = c;
  p.filter = filter;
  p.transmit = transmit;
  return p;
}
}  // namespace

// One side of a checker: a colour (with or without `color`) or a pigment { ... }.
Pigment Parser::parse_checker_entry(const Token& at) {
  const Token t = peek();
  if (t.is("pigment")) {
    Pigment p = default_texture_.pigment;
    parse_pigment(p, next());
    return p;
  }
  if (const Value* v = find_of_kind(t, Value::Kind::Pigment)) {
    next();
    return v->pigment;
  }
  if (!(starts_color(t) || starts_expression(t))) {
    unexpected(next(), "after " + at.describe() + " (expected a colour or pigment)");
  }
  const RGBFT c = parse_rgbft();
  return solid(c.rgb, c.filter, c.transmit);
}

// checker, brick and hexagon with their pigments (two, two, three; POV-Ray's default colours
// when none are given) and brick's brick_size and mortar.
Pigment Parser::parse_list_pattern(const Token& t, const Transform& transform, bool entries) {
  Pigment c;
  c.pattern = t.is("checker") ? Pigment::Pattern::Checker
              : t.is("brick") ? Pigment::Pattern::Brick
                              : Pigment::Pattern::Hexagon;
  c.transform = transform;
  const std::size_t count = c.pattern == Pigment::Pattern::Hexagon ? 3 : 2;
  if (!entries) return c;
  const Token& n = peek();
  if (n.is("pigment") || starts_color(n) || starts_expression(n) ||
      find_of_kind(n, Value::Kind::Pigment)) {
    for (std::size_t i = 0; i < count; ++i) {
      if (i > 0) skip_comma();
      // The colours after the first are optional (POV-Ray keeps its defaults for the rest).
      const Token& m = peek();
      if (i > 0 && !(m.is("pigment") || starts_color(m) || starts_expression(m) ||
                     find_of_kind(m, Value::Kind::Pigment)))
        break;
      c.checker.push_back(parse_checker_entry(t));
    }
  }
  // POV-Ray's default colours: checker blue and green; brick grey mortar and red brick;
  // hexagon blue, green and red.
  const std::vector<Pigment> defaults =
      c.pattern == Pigment::Pattern::Checker
          ? std::vector<Pigment>{solid({0, 0, 1}), solid({0, 1, 0})}
      : c.pattern == Pigment::Pattern::Brick
          ? std::vector<Pigment>{solid({0.5, 0.5, 0.5}), solid({0.6, 0.15, 0.15})}
          : std::vector<Pigment>{solid({0, 0, 1}), solid({0, 1, 0}), solid({1, 0, 0})};
  for (std::size_t i = c.checker.size(); i < count; ++i) c.checker.push_back(defaults[i]);
  parse_list_modifiers(t, c);
  return c;
}

void Parser::parse_list_modifiers(const Token&, Pigment& c) {
  if (c.pattern == Pigment::Pattern::Brick) {
    for (;;) {
      const Token m = peek();
      if (m.is("brick_size")) {
        next();
        const Token at = peek();
        const Numeric v = parse_expression();
        c.brick_size = v.is_float() ? Vec3(v.c[0], v.c[0], v.c[0]) : Vec3(v.c[0], v.c[1], v.c[2]);
        if (!(c.brick_size.x > 0 && c.brick_size.y > 0 && c.brick_size.z > 0))
          fail(at, "a 'brick_size' must be positive");
      } else if (m.is("mortar")) {
        next();
        c.mortar = parse_float();
      } else {
        break;
      }
    }
  }
}

namespace {
struct PatternWord {
  const char* word;
  Pigment::Pattern pattern;
  Wave wave;
};
// POV-Ray's valued patterns in the subset; bumps and spotted are bozo's noise under other
// names, marble, wood and spiral1 default to the triangle wave (POV-Ray's documented defaults).
constexpr PatternWord kPatternWords[] = {
    {"bozo", Pigment::Pattern::Bozo, Wave::Ramp},
    {"spotted", Pigment::Pattern::Bozo, Wave::Ramp},
    {"bumps", Pigment::Pattern::Bozo, Wave::Ramp},
    {"granite", Pigment::Pattern::Granite, Wave::Ramp},
    {"marble", Pigment::Pattern::Marble, Wave::Triangle},
    {"wood", Pigment::Pattern::Wood, Wave::Triangle},
    {"agate", Pigment::Pattern::Agate, Wave::Ramp},
    {"wrinkles", Pigment::Pattern::Wrinkles, Wave::Ramp},
    {"crackle", Pigment::Pattern::Crackle, Wave::Ramp},
    {"leopard", Pigment::Pattern::Leopard, Wave::Ramp},
    {"radial", Pigment::Pattern::Radial, Wave::Ramp},
    {"ripples", Pigment::Pattern::Ripples, Wave::Ramp},
    {"waves", Pigment::Pattern::Waves, Wave::Ramp},
    {"onion", Pigment::Pattern::Onion, Wave::Ramp},
    {"spherical", Pigment::Pattern::Spherical, Wave::Ramp},
    {"cylindrical", Pigment::Pattern::Cylindrical, Wave::Ramp},
    {"planar", Pigment::Pattern::Planar, Wave::Ramp},
    {"boxed", Pigment::Pattern::Boxed, Wave::Ramp},
    {"dents", Pigment::Pattern::Dents, Wave::Ramp},
    {"spiral1", Pigment::Pattern::Spiral1, Wave::Triangle},
    {"spiral2", Pigment::Pattern::Spiral2, Wave::Triangle},
};

bool valued(const Pigment& p) {
  return !p.is_solid() && !p.is_list() && p.pattern != Pigment::Pattern::ImageMap;
}
}  // namespace

bool Parser::parse_pattern_item(const Token& t, Pigment& p) {
  for (const PatternWord& w : kPatternWords) {
    if (!t.is(w.word)) continue;
    next();
    Pigment c;
    c.pattern = w.pattern;
    c.wave = w.wave;
    c.transform = p.transform;
    if (w.pattern == Pigment::Pattern::Spiral1 || w.pattern == Pigment::Pattern::Spiral2) {
      c.spiral_arms = clamp_to_int(parse_float(), -(1 << 20), 1 << 20);
    }
    if (w.pattern == Pigment::Pattern::Ripples || w.pattern == Pigment::Pattern::Waves) {
      c.wave_sources = number_of_waves_;
      if (!first_wave_pattern_) first_wave_pattern_ = t;
    }
    if (w.pattern == Pigment::Pattern::Radial) {
      // POV-Ray's own default map for radial (measured on its renders): cyan, yellow,
      // magenta and back to cyan.
      c.color_map = {{0, {{0, 1, 1}, 0, 0}},
                     {1.0 / 3, {{1, 1, 0}, 0, 0}},
                     {2.0 / 3, {{1, 0, 1}, 0, 0}},
                     {1, {{0, 1, 1}, 0, 0}}};
    }
    p = c;
    return true;
  }
  auto needs_pattern = [&] {
    if (!valued(p)) fail(t, "'" + t.text + "' needs a pattern before it (bozo, marble, ...)");
  };
  auto fractal = [&](Pigment::Pattern kind) {
    Pigment c;
    c.pattern = kind;
    c.transform = p.transform;
    if (kind == Pigment::Pattern::Julia) {
      const Vec3 k = uv_vector();
      c.julia_re = k.x;
      c.julia_im = k.y;
      skip_comma();
    }
    const Token at = peek();
    const double n = parse_float();
    if (!(n >= 1 && n <= 1e7)) fail(at, "a fractal pattern's iterations must be from 1 to 1e7");
    c.max_iterations = static_cast<int>(n);
    p = c;
  };
  if (t.is("quilted")) {
    next();
    Pigment c;
    c.pattern = Pigment::Pattern::Quilted;
    c.frequency = 0;  // POV-Ray's: the value is not wrapped unless a frequency is given
    c.transform = p.transform;
    p = c;
  } else if (t.is("control0") || t.is("control1")) {
    next();
    if (p.pattern != Pigment::Pattern::Quilted)
      fail(t, "'" + t.text + "' needs 'quilted' before it");
    (t.is("control0") ? p.control0 : p.control1) = parse_float();
  } else if (t.is("mandel")) {
    next();
    fractal(Pigment::Pattern::Mandel);
  } else if (t.is("julia")) {
    next();
    fractal(Pigment::Pattern::Julia);
  } else if (t.is("exponent") &&
             (p.pattern == Pigment::Pattern::Mandel || p.pattern == Pigment::Pattern::Julia)) {
    next();
    const Token at = peek();
    const double e = parse_float();
    if (!(e >= 2 && e <= 33 && e == std::floor(e)))
      fail(at, "a fractal 'exponent' must be a whole number from 2 to 33");
    p.fractal_exponent = static_cast<int>(e);
  } else if ((t.is("interior") || t.is("exterior")) &&
             (p.pattern == Pigment::Pattern::Mandel || p.pattern == Pigment::Pattern::Julia)) {
    fail(t, "a fractal pattern's '" + t.text + "' type" + std::string(outside_subset()));
  } else if (t.is("function")) {
    // function { ... }: the function's value at the point, wrapped into [0, 1).
    const Token k = next();
    Pigment c;
    c.pattern = Pigment::Pattern::Function;
    c.function = parse_function_block(k);
    if (c.function->params < 3)
      fail(k, fmt::format("a 'function' pattern takes x, y and z, not {} parameters",
                          c.function->params));
    c.transform = p.transform;
    p = c;
  } else if (t.is("pigment_pattern")) {
    // pigment_pattern { }: the pigment's grey at the point, read like a function's value.
    Pigment c;
    c.pattern = Pigment::Pattern::Function;
    c.function = parse_pigment_pattern(next());
    c.transform = p.transform;
    p = c;
  } else if (t.is("gradient")) {
    next();
    const Token at = peek();
    const Vec3 g = parse_vector();
    if (length(g) == 0) fail(at, "a 'gradient' direction must not be zero");
    Pigment c;
    c.pattern = Pigment::Pattern::Gradient;
    c.gradient = normalize(g);  // POV-Ray's: only the direction counts
    c.transform = p.transform;
    p = c;
  } else if (t.is("turbulence")) {
    next();
    p.turbulence = parse_vector();
  } else if (t.is("noise_generator")) {
    next();
    parse_noise_generator();
  } else if (t.is("octaves")) {
    next();
    const Token at = peek();
    const double o = parse_float();
    if (!(o >= 1 && o <= 10)) fail(at, "'octaves' must be from 1 to 10");
    p.octaves = static_cast<int>(o);
  } else if (t.is("omega")) {
    next();
    p.omega = parse_float();
  } else if (t.is("lambda")) {
    next();
    p.lambda = parse_float();
  } else if (t.is("frequency")) {
    next();
    p.frequency = parse_float();
  } else if (t.is("phase")) {
    next();
    p.phase = parse_float();
  } else if (t.is("ramp_wave") || t.is("triangle_wave") || t.is("sine_wave") ||
             t.is("scallop_wave") || t.is("cubic_wave") || t.is("poly_wave")) {
    next();
    p.wave = t.is("ramp_wave")       ? Wave::Ramp
             : t.is("triangle_wave") ? Wave::Triangle
             : t.is("sine_wave")     ? Wave::Sine
             : t.is("scallop_wave")  ? Wave::Scallop
             : t.is("cubic_wave")    ? Wave::Cubic
                                     : Wave::Poly;
    if (p.wave == Wave::Poly) p.wave_exponent = starts_expression(peek()) ? parse_float() : 1;
  } else if (t.is("agate_turb")) {
    next();
    p.agate_turb = parse_float();
  } else if (t.is("form")) {
    next();
    needs_pattern();
    p.crackle_form = parse_vector();
  } else if (t.is("metric")) {
    next();
    needs_pattern();
    const Token at = peek();
    p.crackle_metric = parse_float();
    if (!(p.crackle_metric > 0 && p.crackle_metric <= 100))
      fail(at, "a crackle 'metric' must be above 0 (and at most 100)");
  } else if (t.is("offset") && p.pattern == Pigment::Pattern::Crackle) {
    next();
    p.crackle_offset = parse_float();
  } else if (t.is("warp")) {
    // warp { turbulence ... [octaves omega lambda] }: the turbulence warp.
    next();
    expect_symbol("{", t);
    for (;;) {
      const Token m = peek();
      if (m.kind == TokenKind::End) unterminated(t);
      if (m.is("}")) {
        next();
        break;
      }
      if (!(m.is("turbulence") || m.is("octaves") || m.is("omega") || m.is("lambda"))) {
        fail(m, "'warp { " + m.text + " }'" + std::string(outside_subset()) +
                    " (the subset has the turbulence warp)");
      }
      parse_pattern_item(m, p);
    }
  } else if (t.is("translate") || t.is("rotate") || t.is("scale") || t.is("matrix") ||
             t.is("transform")) {
    next();
    parse_transform_item(t, p.transform);
  } else {
    return false;
  }
  return true;
}

void Parser::parse_pigment(Pigment& p, const Token& keyword) {
  expect_symbol("{", keyword);
  parse_pigment_items(p, keyword, "}");
}

void Parser::parse_pigment_items(Pigment& p, const Token& keyword, const char* close) {
  bool first = true;
  bool uv = false;
  for (;;) {
    const Token t = peek();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is(close)) {
      next();
      if (uv) p.uv_mapping = true;
      if (p.pattern == Pigment::Pattern::Average && p.pigment_map.empty())
        fail(keyword, "an 'average' pigment needs a pigment_map");
      if ((p.pattern == Pigment::Pattern::Mandel || p.pattern == Pigment::Pattern::Julia) &&
          p.color_map.empty() && p.pigment_map.empty())
        fail(keyword, "a fractal pigment without a color_map (POV-Ray's own default colours)" +
                          std::string(outside_subset()));
      return;
    }
    const Value::Kind kind = in_density_ ? Value::Kind::Density : Value::Kind::Pigment;
    if (const Value* v = find_of_kind(t, kind); v && first) {
      next();
      p = v->pigment;
    } else if (t.is("checker") || t.is("brick") || t.is("hexagon")) {
      next();
      p = parse_list_pattern(t, p.transform);
    } else if (t.is("average")) {
      next();
      Pigment c;
      c.pattern = Pigment::Pattern::Average;
      c.transform = p.transform;
      p = c;
    } else if (t.is("color_map") || t.is("colour_map")) {
      if (!valued(p)) {
        fail(t, "'" + t.text + "' needs a pattern before it (gradient, bozo, marble, ...)");
      }
      parse_color_map(p.color_map, next());
      p.pigment_map.clear();
    } else if (t.is(in_density_ ? "density_map" : "pigment_map")) {
      if (!valued(p))
        fail(t, "'" + t.text + "' needs a pattern before it (gradient, bozo, marble, ...)");
      parse_pigment_map(p, next());
    } else if (t.is("image_map")) {
      Pigment c;
      c.transform = p.transform;
      parse_image_map(c, next());
      p = c;
    } else if (t.is("uv_mapping")) {
      next();
      uv = true;
    } else if (t.is("quick_color") || t.is("quick_colour")) {
      next();
      parse_color();  // only used by POV-Ray at +Q5 and lower
    } else if (parse_pattern_item(t, p)) {
      // read
    } else if (starts_color(t) || starts_expression(t)) {
      const Numeric c = parse_color_expression();
      const Transform keep = p.transform;
      p = solid({c.c[0], c.c[1], c.c[2]}, c.c[3], c.c[4]);
      p.transform = keep;
    } else {
      unexpected(next(), in_density_ ? "in 'density'" : "in 'pigment'");
    }
    first = false;
  }
}

void Parser::parse_map_entries(const Token& keyword,
                               const std::function<std::size_t(const Token&)>& entry) {
  expect_symbol("{", keyword);
  std::size_t size = 0;
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) break;
    if (!t.is("[")) fail(t, "expected '[' or '}' in '" + keyword.text + "', found " + t.describe());
    size = entry(t);
    if (size > 256) fail(t, "a " + keyword.text + " has at most 256 entries");
  }
  if (size == 0) fail(keyword, "a '" + keyword.text + "' needs at least one entry");
}

double Parser::parse_map_value(Pigment::Pattern pattern) {
  // An `average` map's weights may be left out (1).
  if (pattern == Pigment::Pattern::Average && !(starts_expression(peek()) && !starts_color(peek())))
    return 1;
  const double v = parse_float();
  skip_comma();
  return v;
}

// pigment_map { [value pigment-items] ... }: each entry is what a pigment { } holds.
void Parser::parse_pigment_map(Pigment& p, const Token& keyword) {
  p.pigment_map.clear();
  parse_map_entries(keyword, [&](const Token& open) {
    PigmentMapEntry e;
    e.value = parse_map_value(p.pattern);
    e.pigment = default_texture_.pigment;
    parse_pigment_items(e.pigment, open, "]");
    p.pigment_map.push_back(std::move(e));
    return p.pigment_map.size();
  });
  p.color_map.clear();
}

// normal { [Identifier] pattern [amount] [bump_size B] [accuracy A] modifiers... }
void Parser::parse_normal(Normal& n, const Token& keyword) {
  expect_symbol("{", keyword);
  parse_normal_items(n, keyword, "}");
}

void Parser::parse_normal_items(Normal& n, const Token& keyword, const char* close) {
  bool first = true;
  bool uv = false;
  for (;;) {
    const Token t = peek();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is(close)) {
      next();
      break;
    }
    if (const Value* v = find_of_kind(t, Value::Kind::Normal); v && first) {
      next();
      n = v->normal;
    } else if (t.is("bump_size")) {
      next();
      n.amount = parse_float();
    } else if (t.is("accuracy")) {
      next();
      const Token at = peek();
      n.accuracy = parse_float();
      if (!(n.accuracy > 0)) fail(at, "a normal's 'accuracy' must be greater than 0");
    } else if (t.is("uv_mapping")) {
      next();
      uv = true;
    } else if (t.is("normal_map")) {
      next();
      if (!valued(n.pattern))
        fail(t, "'normal_map' needs a pattern before it (gradient, bozo, marble, ...)");
      n.normal_map.clear();
      parse_map_entries(t, [&](const Token& open) {
        NormalMapEntry entry;
        entry.value = parse_float();
        skip_comma();
        parse_normal_items(entry.normal, open, "]");
        n.normal_map.push_back(std::move(entry));
        return n.normal_map.size();
      });
    } else if (t.is("slope_map")) {
      next();
      if (!valued(n.pattern))
        fail(t, "'slope_map' needs a pattern before it (gradient, bozo, marble, ...)");
      n.slope_map.clear();
      parse_map_entries(t, [&](const Token&) {
        Normal::SlopeEntry entry;
        entry.value = parse_float();
        skip_comma();
        const Vec3 hs = uv_vector();
        entry.height = hs.x;
        entry.slope = hs.y;
        const Token close = next();
        if (!close.is("]"))
          fail(close, "expected ']' after a slope_map entry, found " + close.describe());
        n.slope_map.push_back(entry);
        return n.slope_map.size();
      });
    } else if (t.is("checker") || t.is("brick") || t.is("hexagon") || t.is("image_map")) {
      fail(t, "'normal { " + t.text + " }'" + std::string(outside_subset()));
    } else if (t.is("bump_map")) {
      next();
      Pigment image;
      image.transform = n.pattern.transform;
      n.palette_indices.reset();
      parse_image_map(image, t, &n);
      n.pattern = image;
    } else if (parse_pattern_item(t, n.pattern)) {
      // A pattern keyword may be followed by the bump height, after a comma or not.
      const bool pattern_word = std::any_of(std::begin(kPatternWords), std::end(kPatternWords),
                                            [&](const PatternWord& w) { return t.is(w.word); });
      if ((pattern_word || t.is("gradient") || t.is("pigment_pattern") || t.is("quilted") ||
           t.is("mandel") || t.is("julia")) &&
          (starts_expression(peek()) || peek().is(","))) {
        skip_comma();
        n.amount = parse_float();
      }
    } else {
      unexpected(next(), "in 'normal'");
    }
    first = false;
  }
  if (uv && n.pattern.pattern == Pigment::Pattern::ImageMap)
    fail(keyword, "a uv-mapped bump_map" + std::string(outside_subset()));
  if (!valued(n.pattern) && n.pattern.pattern != Pigment::Pattern::ImageMap && !plain_normal_)
    fail(keyword, "a 'normal' needs a pattern (bumps, dents, wrinkles, ...)");
  if (uv) n.pattern.uv_mapping = true;
}

void Parser::parse_color_map(std::vector<ColorMapEntry>& map, const Token& keyword) {
  expect_symbol("{", keyword);
  map.clear();
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) break;
    if (const Value* v = find_of_kind(t, Value::Kind::ColorMap); v && map.empty()) {
      map = v->color_map;
      continue;
    }
    if (!t.is("[")) fail(t, "expected '[' or '}' in '" + keyword.text + "', found " + t.describe());
    ColorMapEntry e;
    e.value = parse_float();
    skip_comma();
    if (!(starts_color(peek()) || starts_expression(peek()))) {
      unexpected(next(), "in a '" + keyword.text + "' entry (expected a colour)");
    }
    const Token colour_at = peek();
    e.colour = parse_rgbft();
    // POV-Ray's old range syntax, [v1, v2 colour1 colour2]: what was read is v2.
    std::optional<ColorMapEntry> second;
    if (!peek().is("]") && (starts_color(peek()) || starts_expression(peek()))) {
      if (starts_color(colour_at))
        fail(peek(), "expected ']' after the colour, found " + peek().describe());
      second = ColorMapEntry{e.colour.rgb.r, {}};
      e.colour = parse_rgbft();
      skip_comma();
      second->colour = parse_rgbft();
    }
    const Token close = next();
    if (!close.is("]")) fail(close, "expected ']' after the colour, found " + close.describe());
    // Values may decrease (woods.inc has one that does): as in POV-Ray the map is searched in
    // order for the first entry at or above the value.
    for (const std::optional<ColorMapEntry>& entry : {std::optional<ColorMapEntry>(e), second}) {
      if (!entry) continue;
      map.push_back(*entry);
    }
    if (map.size() > 256) fail(t, "a color_map has at most 256 entries");
  }
  if (map.empty()) fail(keyword, "a '" + keyword.text + "' needs at least one entry");
}

// image_map { [png|jpeg|tga|ppm|pgm|tiff|exr|hdr] "file" [map_type 0/1/2/5] [once]
//             [interpolate n] [use_color|use_index] [filter all F] [transmit all T] [gamma g] }
// bump_map { [type] "file" [map_type n] [once] [interpolate n] [use_color|use_index]
//            [bump_size B] }: the same image, read without gamma (POV-Ray reads a bump map's
// file values as they are).
void Parser::parse_image_map(Pigment& p, const Token& keyword, Normal* bump) {
  expect_symbol("{", keyword);
  p.pattern = Pigment::Pattern::ImageMap;
  Token t = peek();
  static const char* const types[] = {"png", "jpeg", "tga", "ppm", "pgm", "tiff", "exr", "hdr"};
  for (const char* type : types) {
    if (t.is(type)) {
      next();
      t = peek();
      break;
    }
  }
  if (t.is("gif") || t.is("iff") || t.is("sys") || t.is("bmp") || t.is("function")) {
    fail(t, "image type '" + t.text + "'" + outside_subset());
  }
  const Token at = peek();
  const std::string name = parse_string_expression();
  std::optional<double> gamma;
  bool use_index = false;
  for (;;) {
    const Token m = next();
    if (m.kind == TokenKind::End) unterminated(keyword);
    if (m.is("}")) break;
    if (m.is("map_type")) {
      const Token v = peek();
      const double type = parse_float();
      const int i = clamp_to_int(type, -1, 8);
      if (type != i || !(i == 0 || i == 1 || i == 2 || i == 5))
        fail(v, fmt::format("'map_type {}' is not one of POV-Ray 3.7's image map types (0 "
                            "planar, 1 spherical, 2 cylindrical, 5 torus)",
                            type));
      p.map_type = i;
    } else if (m.is("once")) {
      p.once = true;
    } else if (m.is("interpolate")) {
      const Token v = peek();
      const int i = clamp_to_int(parse_float(), -1, 5);
      if (i != 0 && i != 2 && i != 4)
        fail(v, fmt::format("interpolate {}{} (0, 2 and 4 are in it)", i, outside_subset()));
      p.interpolate = i;
    } else if (m.is("use_color") || m.is("use_colour") || m.is("use_index")) {
      // Only a bump map's heights depend on it; a pigment shows the colours either way.
      use_index = m.is("use_index");
    } else if (bump && m.is("bump_size")) {
      bump->amount = parse_float();
    } else if (!bump && (m.is("filter") || m.is("transmit"))) {
      const Token a = next();
      if (!a.is("all"))
        fail(a, "'" + m.text + "' for single palette entries" + std::string(outside_subset()) +
                    " (use '" + m.text + " all')");
      (m.is("filter") ? p.image_filter_all : p.image_transmit_all) = parse_float();
    } else if (!bump && m.is("gamma")) {
      const Token v = peek();
      const double g = parse_float();
      if (!(g > 0)) fail(v, "an image 'gamma' must be positive");
      gamma = g;
    } else if (bump && m.is("gamma")) {
      fail(m, "'gamma' in a bump_map" + std::string(outside_subset()));
    } else {
      unexpected(m, "in '" + keyword.text + "'");
    }
  }
  // Found like an include file.
  std::string error = fmt::format("image map \"{}\": not read from an in-memory file set", name);
  if (!files) p.image = load_image_map(name, search_dirs(), gamma, error);
  if (!p.image) fail(at, error);
  files_read_.push_back(p.image->path);
  if (bump && use_index) {
    // POV-Ray's use_index: a palette image's heights are its indices (other images keep
    // their grey).
    HeightImage indexed;
    std::string why;
    const std::filesystem::path path(p.image->path);
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".png" && read_height_png(path, indexed, why) && indexed.palette) {
      auto indices = std::make_shared<std::vector<int>>(indexed.heights.size());
      for (std::size_t i = 0; i < indexed.heights.size(); ++i)
        (*indices)[i] = static_cast<int>(indexed.heights[i] / 256);
      bump->palette_indices = std::move(indices);
    }
  }
}

void Parser::parse_finish(Finish& f, const Token& keyword) {
  expect_symbol("{", keyword);
  bool diffuse_albedo = false, phong_albedo = false, specular_albedo = false;
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) break;
    auto albedo = [&](bool& flag) {
      if (peek().is("albedo")) {
        next();
        flag = true;
      }
    };
    if (const Value* v = find_of_kind(t, Value::Kind::Finish)) {
      f = v->finish;
    } else if (t.is("ambient")) {
      f.ambient = parse_color();
    } else if (t.is("emission")) {
      f.emission = parse_color();
    } else if (t.is("diffuse")) {
      albedo(diffuse_albedo);
      f.diffuse = parse_float();
      if (peek().is(",")) {
        next();
        f.diffuse_back = parse_float();
      }
    } else if (t.is("brilliance")) {
      f.brilliance = parse_float();
      if (peek().is(","))
        fail(peek(),
             "brilliance with a second value (brilliance_out)" + std::string(outside_subset()));
    } else if (t.is("phong")) {
      albedo(phong_albedo);
      f.phong = parse_float();
    } else if (t.is("phong_size")) {
      const Token at = peek();
      f.phong_size = parse_float();
      if (!(f.phong_size > 0)) fail(at, "'phong_size' must be positive");
    } else if (t.is("specular")) {
      albedo(specular_albedo);
      f.specular = parse_float();
    } else if (t.is("roughness")) {
      const Token at = peek();
      f.roughness = parse_float();
      if (!(f.roughness > 0)) fail(at, "'roughness' must be positive");
    } else if (t.is("metallic")) {
      f.metallic = starts_expression(peek()) ? parse_float() : 1.0;
    } else if (t.is("reflection")) {
      if (peek().is("{")) {
        next();
        // reflection { [min,] max [fresnel] [falloff F] [exponent E] [metallic M] }
        f.reflection_min = parse_color();
        skip_comma();
        bool second = false;
        if (starts_color(peek()) || starts_expression(peek())) {
          f.reflection = parse_color();
          second = true;
        } else {
          f.reflection = f.reflection_min;
        }
        for (;;) {
          const Token m = next();
          if (m.kind == TokenKind::End) unterminated(t);
          if (m.is("}")) break;
          if (m.is("fresnel")) {
            f.fresnel_reflection = starts_expression(peek()) ? parse_float() != 0 : true;
            if (f.fresnel_reflection && !second) f.reflection_min = Color(0);
          } else if (m.is("falloff")) {
            f.reflection_falloff = parse_float();
          } else if (m.is("exponent")) {
            const Token at = peek();
            const double e = parse_float();
            if (!(e > 0)) fail(at, "a reflection 'exponent' must be positive");
            f.reflection_exponent = 1 / e;
          } else if (m.is("metallic")) {
            f.reflect_metallic = starts_expression(peek()) ? parse_float() : 1.0;
          } else {
            unexpected(m, "in 'reflection'");
          }
        }
      } else {
        f.reflection = parse_color();
        f.reflection_min = f.reflection;
        f.reflection_falloff = 1;
        f.fresnel_reflection = false;
      }
    } else if (t.is("reflection_exponent")) {
      const Token at = peek();
      const double e = parse_float();
      if (!(e > 0)) fail(at, "'reflection_exponent' must be positive");
      f.reflection_exponent = 1 / e;
    } else if (t.is("conserve_energy")) {
      f.conserve_energy = true;
    } else if (t.is("irid")) {
      // irid { amount [thickness T] [turbulence t] }
      expect_symbol("{", t);
      f.irid = parse_float();
      for (;;) {
        const Token m = next();
        if (m.kind == TokenKind::End) unterminated(t);
        if (m.is("}")) break;
        if (m.is("thickness")) {
          f.irid_thickness = parse_float();
        } else if (m.is("turbulence")) {
          f.irid_turbulence = parse_float();
        } else {
          unexpected(m, "in 'irid'");
        }
      }
    } else if (t.is("crand")) {
      const Token at = peek();
      f.crand = parse_float();
      if (!(f.crand >= 0)) fail(at, "'crand' must not be negative");
    } else {
      unexpected(t, "in 'finish'");
    }
  }
  // POV-Ray's `albedo` keywords rescale so that 1 means all light comes back.
  f.brilliance_adjust = diffuse_albedo ? (f.brilliance + 1) / 2 : 1;
  if (phong_albedo) f.phong *= (f.phong_size + 1) / 2;
  if (specular_albedo) {
    const double r = 1 / f.roughness;
    f.specular *= (r + 2) / (4 * (2 - std::pow(2.0, -r / 2)));
  }
}

void Parser::parse_texture(Texture& tex, const Token& keyword) {
  expect_symbol("{", keyword);
  parse_texture_items(tex, keyword, "}");
}

namespace {
bool is_texture_pattern_word(const Token& t) {
  return t.is("gradient") || t.is("average") || t.is("quilted") || t.is("mandel") ||
         t.is("julia") ||
         std::any_of(std::begin(kPatternWords), std::end(kPatternWords),
                     [&](const PatternWord& w) { return t.is(w.word); });
}
}  // namespace

void Parser::parse_texture_items(Texture& tex, const Token& keyword, const char* close) {
  bool first = true;
  bool uv = false;
  // A valued pattern was given (it needs a texture_map) and where.
  std::optional<Token> pattern_at;
  for (;;) {
    const Token t = peek();
    if (t.kind == TokenKind::End) unterminated(keyword);
    // A pattern and its modifiers are read from where they start (parse_pattern_item).
    if (t.is("translate") || t.is("rotate") || t.is("scale") || t.is("matrix") ||
        t.is("transform")) {
      next();
      Transform tr;
      parse_transform_item(t, tr);
      tex.transform_by(tr);
      first = false;
      continue;
    }
    if (is_texture_pattern_word(t) && !tex.patterned() && !pattern_at) {
      Texture patterned_tex = default_texture_;
      patterned_tex.pigment = Pigment{};
      if (t.is("average")) {
        next();
        patterned_tex.pigment.pattern = Pigment::Pattern::Average;
      } else {
        parse_pattern_item(t, patterned_tex.pigment);
      }
      tex = std::move(patterned_tex);
      pattern_at = t;
      first = false;
      continue;
    }
    if (pattern_at && !t.is("texture_map") && parse_pattern_item(t, tex.pigment)) {
      first = false;
      continue;
    }
    next();
    if (t.is(close)) {
      if (pattern_at && !tex.patterned())
        fail(*pattern_at,
             "a texture pattern ('texture { " + pattern_at->text + " ... }') needs a texture_map");
      if (uv) tex.set_uv_mapping();
      return;
    }
    const bool patterned = tex.patterned() || pattern_at;
    if (const Value* v = find_of_kind(t, Value::Kind::Texture); v && first) {
      tex = v->texture;
    } else if (t.is("uv_mapping")) {
      uv = true;
    } else if (patterned && (t.is("pigment") || t.is("finish") || t.is("normal"))) {
      fail(t, "'" + t.text + "' cannot appear in a patterned texture (give it to its entries)");
    } else if (t.is("pigment")) {
      parse_pigment(tex.pigment, t);
    } else if (t.is("finish")) {
      parse_finish(tex.finish, t);
    } else if (t.is("normal")) {
      if (!tex.normal) tex.normal = Normal{};
      parse_normal(*tex.normal, t);
    } else if (t.is("checker") || t.is("brick") || t.is("hexagon")) {
      // texture { checker texture { } texture { } }: the entries are textures.
      const Texture base = default_texture_;
      Texture patterned_tex = base;
      patterned_tex.pigment = parse_list_pattern(t, Transform{}, false);
      const std::size_t count = patterned_tex.pigment.pattern == Pigment::Pattern::Hexagon ? 3 : 2;
      for (std::size_t i = 0; i < count; ++i) {
        if (i > 0) skip_comma();
        const Token e = next();
        if (!e.is("texture"))
          fail(e, "expected 'texture' for an entry of '" + t.text + "', found " + e.describe());
        TextureMapEntry entry;
        entry.texture = base;
        parse_texture(entry.texture, e);
        patterned_tex.map.push_back(std::move(entry));
      }
      parse_list_modifiers(t, patterned_tex.pigment);
      tex = std::move(patterned_tex);
    } else if (t.is("texture_map")) {
      if (!pattern_at)
        fail(t, "'texture_map' needs a pattern before it (gradient, bozo, marble, ...)");
      parse_texture_map(tex, t);
    } else if (t.is("image_map")) {
      fail(t,
           "texture patterns ('texture { " + t.text + " ... }')" + std::string(outside_subset()));
    } else {
      unexpected(t, "in 'texture'");
    }
    first = false;
  }
}

// texture_map { [value texture-items] ... }: each entry is what a texture { } holds.
void Parser::parse_texture_map(Texture& tex, const Token& keyword) {
  tex.map.clear();
  parse_map_entries(keyword, [&](const Token& open) {
    TextureMapEntry e;
    e.value = parse_map_value(tex.pigment.pattern);
    e.texture = default_texture_;
    parse_texture_items(e.texture, open, "]");
    tex.map.push_back(std::move(e));
    if (tex.pigment.pattern == Pigment::Pattern::Average && tex.map.size() > kMaxAverageEntries)
      fail(open, fmt::format("an 'average' texture_map of more than {} entries{}",
                             kMaxAverageEntries, outside_subset()));
    return tex.map.size();
  });
}

void Parser::layer_texture(Texture& top, Texture below, const Token& at) {
  if (top.patterned() || below.patterned())
    fail(at, std::string("a layered texture with a patterned layer") + outside_subset());
  std::vector<Texture> rest = std::move(below.under);
  below.under.clear();
  top.under.push_back(std::move(below));
  for (Texture& layer : rest) top.under.push_back(std::move(layer));
  if (top.under.size() + 1 > kMaxTextureLayers)
    fail(at, "a layered texture of more than " + std::to_string(kMaxTextureLayers) + " layers");
}

// noise_generator 1, 2 or 3: which of POV-Ray's Perlin noises a pattern uses. Read and checked;
// the built-in engine's noise is its own (not POV-Ray's tables) whichever is named.
void Parser::parse_noise_generator() {
  const Token at = peek();
  const double n = parse_float();
  if (!(n == 1 || n == 2 || n == 3)) fail(at, "'noise_generator' must be 1, 2 or 3");
}

// material { [Identifier] texture { } interior { } transforms }: a texture and an interior
// given together; its transforms move the texture (an interior has no place to move).
void Parser::parse_material(MaterialSpec& m, const Token& keyword) {
  expect_symbol("{", keyword);
  bool first = true;
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    Transform tr;
    if (const Value* v = find_of_kind(t, Value::Kind::Material); v && first) {
      m = v->material;
    } else if (t.is("texture")) {
      Texture tex = default_texture_;
      parse_texture(tex, t);
      if (m.texture) layer_texture(tex, std::move(*m.texture), t);
      m.texture = std::move(tex);
    } else if (t.is("interior")) {
      if (!m.interior) m.interior = Interior{};
      parse_interior(*m.interior, t);
    } else if (parse_transform_item(t, tr)) {
      if (m.texture) m.texture->transform_by(tr);
    } else {
      unexpected(t, "in " + keyword.describe());
    }
    first = false;
  }
}

void Parser::parse_interior(Interior& in, const Token& keyword) {
  expect_symbol("{", keyword);
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    if (const Value* v = find_of_kind(t, Value::Kind::Interior)) {
      in = v->interior;
    } else if (t.is("ior")) {
      const Token at = peek();
      in.ior = parse_float();
      if (!(in.ior > 0)) fail(at, "'ior' must be positive");
    } else if (t.is("caustics")) {
      in.caustics = parse_float() * 45;  // POV-Ray keeps it as the exponent of its cos term
    } else if (t.is("fade_distance")) {
      in.fade_distance = parse_float();
    } else if (t.is("fade_power")) {
      in.fade_power = parse_float();
    } else if (t.is("fade_color") || t.is("fade_colour")) {
      in.fade_colour = parse_color();
    } else if (t.is("media")) {
      MediaSpec m;
      parse_media(m, t);
      in.media.push_back(std::move(m));
    } else {
      unexpected(t, "in 'interior'");
    }
  }
}

}  // namespace dispatcher::builtin
