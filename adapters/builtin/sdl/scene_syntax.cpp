// Scene syntax: the top level, camera, lights, sky, global settings and transforms. Objects
// are in object_syntax.cpp, textures in texture_syntax.cpp, expressions in expressions.cpp,
// directives in parser.cpp.
#include "adapters/builtin/render/camera.h"
#include "adapters/builtin/sdl/font.h"
#include "adapters/builtin/sdl/keywords.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/builtin/sdl/parser_internal.h"
#include "adapters/engine.h"

#include <fmt/format.h>

#include <cmath>

namespace dispatcher::builtin {

using namespace parser_internal;

void Parser::unexpected(const Token& t, const std::string& where) const {
  if (t.kind == TokenKind::End) fail(t, "unexpected end of file " + where);
  if (t.kind == TokenKind::Word) {
    const std::string q = "'" + t.text + "'";
    if (is_subset_keyword(t.text)) fail(t, q + " cannot appear " + where);
    if (is_povray_keyword(t.text)) fail(t, q + outside_subset());
    if (const Value* v = find(t.text)) {
      if (v->kind == Value::Kind::Unsupported) fail_unsupported(t, *v);
      fail(t, q + " (declared at " + v->where.prefix().substr(0, v->where.prefix().size() - 2) +
                  ") cannot appear " + where);
    }
    const std::string hint = suggestion(t.text);
    fail(t, "unknown identifier " + q + " " + where +
                (hint.empty() ? " (missing #declare or #include?)" : hint));
  }
  fail(t, "unexpected " + t.describe() + " " + where);
}

void Parser::unterminated(const Token& keyword) const {
  fail(keyword, "unterminated " + keyword.describe() + " block: missing '}'");
}

void Parser::expect_symbol(const char* symbol, const Token& after) {
  const Token t = next();
  if (!t.is(symbol)) {
    fail(t, std::string("expected '") + symbol + "' after " + after.describe() + ", found " +
                t.describe());
  }
}

void Parser::skip_comma() {
  if (peek().is(",")) next();
}

void Parser::parse_scene_item(const Token& t) {
  if (t.is("camera")) {
    CameraSpec c;
    c.loc = t.loc;
    parse_camera(c, t);
    scene_.camera = c;
  } else if (t.is("light_source")) {
    parse_light(t);
  } else if (is_object_keyword(t)) {
    scene_.objects.push_back(parse_object(t));
  } else if (t.is("background")) {
    parse_background(t);
  } else if (t.is("sky_sphere")) {
    parse_sky_sphere(t);
  } else if (t.is("fog")) {
    parse_fog(t);
  } else if (t.is("media")) {
    MediaSpec m;
    parse_media(m, t);
    scene_.media.push_back(std::move(m));
  } else if (t.is("default")) {
    default_directive(t);  // POV-Ray still reads the old `default { }` without '#'

  } else if (t.is("global_settings")) {
    parse_global_settings(t);
  } else {
    unexpected(t, "at the top level of the scene");
  }
}

void Parser::parse_text(ObjectNode& o, const Token& keyword) {
  const Token kind = next();
  if (kind.is("internal"))
    fail(kind, std::string("POV-Ray's internal fonts") + outside_subset() +
                   "; name a TrueType file with 'ttf'");
  if (!kind.is("ttf")) fail(kind, "expected 'ttf' in 'text', found " + kind.describe());
  const Token at = peek();
  const std::string font = parse_string_expression();
  skip_comma();
  const std::string text = parse_string_expression();
  skip_comma();
  const double thickness = parse_float();
  skip_comma();
  const Vec3 offset = parse_vector();
  // Found like an include file; as in POV-Ray, a name without an extension may mean the .ttf.
  if (files) fail(at, fmt::format("font \"{}\": not read from an in-memory file set", font));
  std::vector<std::filesystem::path> names{font};
  if (!std::filesystem::path(font).has_extension()) names.emplace_back(font + ".ttf");
  std::filesystem::path found;
  for (const auto& name : names) {
    for (const auto& d : search_dirs()) {
      const std::filesystem::path c = name.is_absolute() ? name : d / name;
      std::error_code ec;
      if (found.empty() && std::filesystem::is_regular_file(c, ec)) found = c;
    }
  }
  if (found.empty()) fail(at, fmt::format("cannot find the font \"{}\"", font));
  std::string bytes;
  if (!read_text(found, bytes))
    fail(at, fmt::format("cannot read the font \"{}\"", found.string()));
  files_read_.push_back(found);
  std::vector<PlacedGlyph> glyphs;
  try {
    glyphs = lay_out_text(bytes, text, offset);
  } catch (const std::exception& e) {
    fail(at, fmt::format("font \"{}\": {}", found.string(), e.what()));
  }
  // Every glyph is an object of the scene.
  primitives_ += glyphs.size();
  if (primitives_ > limits.objects)
    fail(keyword,
         fmt::format("the scene has more than {} objects (the limit; a runaway loop or macro?)",
                     limits.objects));
  o.kind = ObjectNode::Kind::Union;
  for (const PlacedGlyph& g : glyphs) {
    ObjectNode c;
    c.kind = ObjectNode::Kind::Glyph;
    c.loc = keyword.loc;
    c.glyph = g.outline;
    c.radius = thickness;
    c.transform = Transform::translate(g.position);
    o.children.push_back(std::move(c));
  }
}

std::vector<double> Parser::parse_number_list(const Token& keyword, int n) {
  expect_symbol("<", keyword);
  std::vector<double> v;
  for (int i = 0; i < n; ++i) {
    v.push_back(parse_float());
    // As in POV-Ray, a comma may be left out before a number that does not start with a sign.
    if (i + 1 < n && !peek().is(",") && starts_expression(peek())) continue;
    const Token sep = next();
    if (i + 1 < n && !sep.is(","))
      fail(sep, keyword.describe() + " needs " + std::to_string(n) +
                    " numbers separated by ',', found " + sep.describe());
    if (i + 1 == n && !sep.is(">"))
      fail(sep, "expected '>' after the " + std::to_string(n) + " numbers of " +
                    keyword.describe() + ", found " + sep.describe());
  }
  return v;
}

// translate, rotate, scale, matrix <12 numbers>, transform { ... } / transform Identifier.
bool Parser::parse_transform_item(const Token& t, Transform& out) {
  if (t.is("translate")) {
    out = Transform::translate(parse_vector()) * out;
  } else if (t.is("rotate")) {
    out = Transform::rotate(parse_vector()) * out;
  } else if (t.is("scale")) {
    const Token at = peek();
    const Vec3 s = parse_vector();
    if (s.x == 0 || s.y == 0 || s.z == 0) fail(at, "'scale' by zero");
    out = Transform::scale(s) * out;
  } else if (t.is("matrix")) {
    // Twelve numbers in <...>: more than a vector holds, so they are read one by one.
    expect_symbol("<", t);
    double v[12];
    for (int i = 0; i < 12; ++i) {
      v[i] = parse_float();
      const Token sep = next();
      if (i < 11 && !sep.is(",")) {
        fail(sep, "'matrix' needs 12 numbers separated by ',', found " + sep.describe());
      }
      if (i == 11 && !sep.is(">"))
        fail(sep, "expected '>' after the 12 numbers of 'matrix', found " + sep.describe());
    }
    Transform m;
    if (!Transform::from_matrix(v, m))
      fail(t, "this 'matrix' cannot be inverted (it flattens space)");
    out = m * out;
  } else if (t.is("transform")) {
    Transform tr;
    if (peek().is("{")) {
      parse_transform_block(tr, t);
    } else {
      const Token id = next();
      const Value* v = find_of_kind(id, Value::Kind::Transform);
      if (!v)
        fail(id, "expected a declared transform or '{' after 'transform', found " + id.describe());
      tr = v->transform;
    }
    out = tr * out;
  } else {
    return false;
  }
  return true;
}

void Parser::parse_transform_block(Transform& out, const Token& keyword) {
  expect_symbol("{", keyword);
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    if (const Value* v = find_of_kind(t, Value::Kind::Transform)) {
      out = v->transform * out;
    } else if (t.is("inverse")) {
      std::swap(out.fwd, out.inv);
    } else if (!parse_transform_item(t, out)) {
      unexpected(t, "in 'transform'");
    }
  }
}

namespace {

// The camera types named by one keyword (`cylinder N` takes a number).
std::optional<CameraSpec::Type> camera_type(const Token& t) {
  using T = CameraSpec::Type;
  static const std::pair<const char*, T> kTypes[] = {
      {"perspective", T::Perspective}, {"orthographic", T::Orthographic},
      {"fisheye", T::Fisheye},         {"ultra_wide_angle", T::UltraWideAngle},
      {"omnimax", T::Omnimax},         {"panoramic", T::Panoramic},
      {"spherical", T::Spherical}};
  for (const auto& [word, type] : kTypes)
    if (t.is(word)) return type;
  return std::nullopt;
}

}  // namespace

void Parser::parse_camera(CameraSpec& c, const Token& keyword) {
  expect_symbol("{", keyword);
  // Before #version 3.5 POV-Ray takes each item where it is written (CameraSpec::in_order).
  const bool old_syntax = version_ < 3.5;
  if (old_syntax) c.in_order = true;
  Transform moved;
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    if (const Value* v = find_of_kind(t, Value::Kind::Camera)) {
      c = v->camera;
      if (old_syntax && !c.in_order) settle_camera(c);  // its vectors as they end, then on
    } else if (t.is("cylinder")) {
      const Token at = peek();
      const double n = parse_float();
      if (!(n == 1 || n == 2 || n == 3 || n == 4))
        fail(at, "the cylinder camera's type must be 1, 2, 3 or 4");
      c.type = static_cast<CameraSpec::Type>(static_cast<int>(CameraSpec::Type::Cylinder1) +
                                             static_cast<int>(n) - 1);
    } else if (const auto type = camera_type(t)) {
      c.type = *type;
      if (c.in_order && c.type == CameraSpec::Type::Orthographic)
        size_orthographic(c, c.look_at.value_or(Vec3(0, 0, 1)));
    } else if (t.is("location")) {
      c.location = parse_vector();
    } else if (t.is("look_at")) {
      c.look_at = parse_vector();
      if (c.in_order) aim_camera(c, *c.look_at);
    } else if (t.is("right")) {
      c.right = parse_vector();
      c.right_given = true;
    } else if (t.is("up")) {
      c.up = parse_vector();
      c.up_given = true;
    } else if (t.is("direction")) {
      c.direction = parse_vector();
    } else if (t.is("sky")) {
      c.sky = parse_vector();
    } else if (t.is("angle")) {
      const Token at = peek();
      const double a = parse_float();
      if (c.type == CameraSpec::Type::Perspective || c.type == CameraSpec::Type::Orthographic) {
        if (!(a > 0 && a < 180)) fail(at, "the camera 'angle' must be between 0 and 180 degrees");
      } else if (!(a > 0 && a <= 360)) {
        fail(at, "the camera 'angle' must be between 0 and 360 degrees");
      }
      c.angle = a;
      if (c.in_order && c.type == CameraSpec::Type::Perspective) set_camera_angle(c, a);
      if (c.type == CameraSpec::Type::Spherical && peek().is(",")) {
        next();
        c.v_angle = parse_float();
      }
    } else if (t.is("aperture")) {
      const Token at = peek();
      c.aperture = parse_float();
      if (c.aperture < 0) fail(at, "'aperture' must not be negative");
    } else if (t.is("focal_point")) {
      c.focal_point = parse_vector();
    } else if (t.is("blur_samples")) {
      c.blur_samples = clamp_to_int(parse_float(), 0, 1 << 20);
      if (peek().is(",")) {  // blur_samples min, max
        next();
        parse_float();
      }
    } else if (parse_transform_item(t, c.in_order ? moved : c.transform)) {
      // translate, rotate, scale, matrix, transform: applied to the camera once it is set up
      // (before #version 3.5 at once)
      if (c.in_order) {
        move_camera(c, moved);
        moved = Transform();
      }
    } else {
      unexpected(t, "in 'camera'");
    }
  }
}

void Parser::parse_light(const Token& keyword) {
  ObjectNode node = parse_light_node(keyword);
  scene_.lights.push_back(node.lights.front());
  for (ObjectNode& shape : node.children) scene_.objects.push_back(std::move(shape));
}

void Parser::place_object_lights(const ObjectNode& o, const Transform& parent) {
  const Transform xf = parent * o.transform;
  for (LightSpec l : o.lights) {
    l.transform_by(xf);
    scene_.lights.push_back(l);
  }
  for (const ObjectNode& child : o.children) place_object_lights(child, xf);
}

namespace {
// A node made by parse_light_node: one light and at most its looks_like shape.
bool is_light_node(const ObjectNode& o) {
  return o.kind == ObjectNode::Kind::Union && o.lights.size() == 1 && o.children.size() <= 1;
}
}  // namespace

ObjectNode Parser::parse_light_node(const Token& keyword) {
  expect_symbol("{", keyword);
  LightSpec l;
  bool has_color = false;
  // looks_like { object }: the light's visible shape, moved to the light and with it.
  std::optional<ObjectNode> shape;
  if (const Value* v = find_of_kind(peek(), Value::Kind::Object); v && is_light_node(*v->object)) {
    // light_source { Declared_Light modifiers }: that light, its transforms applied.
    next();
    const ObjectNode& declared = *v->object;
    l = declared.lights.front();
    l.transform_by(declared.transform);
    if (!declared.children.empty()) {
      shape = declared.children.front();
      apply_transform(*shape, declared.transform);
    }
    has_color = true;
  } else {
    l.position = parse_vector();
    skip_comma();
  }
  // Transforms act at once on what is set so far, as in POV-Ray.
  auto transform = [&](const Transform& t) {
    l.transform_by(t);
    if (shape) apply_transform(*shape, t);
  };
  for (;;) {
    const Token t = peek();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) {
      next();
      break;
    }
    if (starts_color(t) || (!has_color && starts_expression(t))) {
      l.color = parse_color();
      has_color = true;
      continue;
    }
    next();
    Transform tr;
    if (parse_transform_item(t, tr)) {
      transform(tr);
    } else if (t.is("fade_distance")) {
      l.fade_distance = parse_float();
    } else if (t.is("fade_power")) {
      l.fade_power = parse_float();
    } else if (t.is("shadowless")) {
      l.shadowless = true;
    } else if (t.is("media_interaction") || t.is("media_attenuation")) {
      const bool on = starts_expression(peek()) ? parse_float() > 0 : true;
      (t.is("media_interaction") ? l.media_interaction : l.media_attenuation) = on;
    } else if (t.is("spotlight")) {
      l.spotlight = true;
    } else if (t.is("cylinder")) {
      fail(t, "a 'cylinder' light" + std::string(outside_subset()));
    } else if (t.is("parallel")) {
      // POV-Ray's parallel light: its rays all run from `position` towards `point_at`.
      l.parallel = true;
      l.parallel_at = t.loc;
    } else if (t.is("point_at") && l.parallel) {
      l.point_at = parse_vector();
    } else if (t.is("point_at") || t.is("radius") || t.is("falloff") || t.is("tightness")) {
      if (!l.spotlight) fail(t, "'" + t.text + "' needs 'spotlight' (or 'parallel') before it");
      if (t.is("point_at")) {
        l.point_at = parse_vector();
      } else {
        const double v = parse_float();
        (t.is("radius") ? l.spot_radius : t.is("falloff") ? l.spot_falloff : l.tightness) = v;
      }
    } else if (t.is("area_light")) {
      l.area = true;
      l.axis1 = parse_vector();
      skip_comma();
      l.axis2 = parse_vector();
      skip_comma();
      const Token at = peek();
      const double size1 = parse_float();
      skip_comma();
      const double size2 = parse_float();
      if (!(size1 >= 1 && size2 >= 1 && size1 < 1025 && size2 < 1025)) {
        fail(at, "an 'area_light' needs 1 to 1024 lights along each axis");
      }
      l.size1 = static_cast<int>(size1), l.size2 = static_cast<int>(size2);
    } else if (t.is("adaptive")) {
      l.adaptive = clamp_to_int(parse_float(), 0, 1 << 20);
    } else if (t.is("jitter")) {
      l.jitter = true;
    } else if (t.is("circular")) {
      l.circular = true;
    } else if (t.is("orient")) {
      l.orient = true;
    } else if (t.is("area_illumination")) {
      l.area_illumination = starts_expression(peek()) ? parse_float() != 0 : true;
      l.area_illumination_at = t.loc;
    } else if (t.is("looks_like")) {
      expect_symbol("{", t);
      const Token o = next();
      if (const Value* v = find_of_kind(o, Value::Kind::Object)) {
        shape = *v->object;  // looks_like { Declared_Object }
      } else {
        if (!is_object_keyword(o)) unexpected(o, "in 'looks_like' (expected an object)");
        shape = parse_object(o);
      }
      const Token close = next();
      if (!close.is("}"))
        fail(close, "expected '}' after the object of 'looks_like', found " + close.describe());
      apply_transform(*shape, Transform::translate(l.position));
    } else {
      unexpected(t, "in 'light_source'");
    }
  }
  if (!has_color) fail(keyword, "a 'light_source' needs a colour after its position");
  if (l.circular && l.area && (l.size1 <= 1 || l.size2 <= 1)) {
    fail(keyword, "a circular area light needs more than 1 light along each axis");
  }
  ObjectNode node;
  node.kind = ObjectNode::Kind::Union;
  node.loc = keyword.loc;
  node.lights.push_back(l);
  if (shape) {
    // POV-Ray: the shape casts no shadow from its light (here: from none, SUBSET.md).
    shape->no_shadow = true;
    node.children.push_back(std::move(*shape));
  }
  return node;
}

void Parser::parse_background(const Token& keyword) {
  expect_symbol("{", keyword);
  scene_.background = parse_rgbft();
  const Token t = next();
  if (t.kind == TokenKind::End) unterminated(keyword);
  if (!t.is("}")) unexpected(t, "in 'background'");
}

// fog { fog_type distance colour fog_offset fog_alt up turbulence turb_depth octaves omega
// lambda transforms }. As in POV-Ray, transforms turn only the `up` vector.
void Parser::parse_fog(const Token& keyword) {
  expect_symbol("{", keyword);
  FogSpec fog;
  for (;;) {
    if (starts_color(peek())) {
      fog.colour = parse_rgbft();
      continue;
    }
    if (starts_expression(peek())) {
      // A colour identifier is the fog's colour; a bare number its distance (POV-Ray's old
      // syntax).
      const Numeric n = parse_expression();
      if (n.is_float())
        fog.distance = n.c[0];
      else
        fog.colour = {{n.c[0], n.c[1], n.c[2]}, n.c[3], n.c[4]};
      continue;
    }
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) break;
    Transform tr;
    if (t.is("fog_type")) {
      const Token at = peek();
      const double v = parse_float();
      if (!(v == 1 || v == 2)) fail(at, "'fog_type' must be 1 (constant) or 2 (ground fog)");
      fog.type = static_cast<int>(v);
    } else if (t.is("distance")) {
      fog.distance = parse_float();
    } else if (t.is("fog_offset")) {
      fog.offset = parse_float();
    } else if (t.is("fog_alt")) {
      fog.alt = parse_float();
    } else if (t.is("up")) {
      fog.up = parse_vector();
    } else if (t.is("turbulence")) {
      fog.turbulent = true;
      fog.turbulence = parse_vector();
    } else if (t.is("turb_depth")) {
      fog.turb_depth = parse_float();
    } else if (t.is("octaves")) {
      fog.turbulent = true;
      fog.octaves = std::clamp(static_cast<int>(parse_float()), 1, 10);
    } else if (t.is("omega")) {
      fog.turbulent = true;
      fog.omega = parse_float();
    } else if (t.is("lambda")) {
      fog.turbulent = true;
      fog.lambda = parse_float();
    } else if (parse_transform_item(t, tr)) {
      fog.up = tr.fwd.vector(fog.up);
    } else {
      unexpected(t, "in 'fog'");
    }
  }
  const double len = length(fog.up);
  if (!(len > 0)) fail(keyword, "the fog's 'up' vector has no length");
  fog.up = fog.up / len;
  if (fog.type == 2 && fog.alt == 0)
    fail(keyword, "a ground fog (fog_type 2) needs a 'fog_alt' other than 0");
  scene_.fogs.push_back(fog);
}

void Parser::parse_sky_sphere(const Token& keyword, SkySphere* declaring) {
  expect_symbol("{", keyword);
  SkySphere sky;
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) break;
    if (const Value* v = find_of_kind(t, Value::Kind::SkySphere)) {
      sky = v->sky;
    } else if (t.is("pigment")) {
      Pigment p;
      parse_pigment(p, t);
      sky.pigments.push_back(p);
    } else if (t.is("emission")) {
      sky.emission = parse_color();
    } else if (!parse_transform_item(t, sky.transform)) {
      unexpected(t, "in 'sky_sphere'");
    }
  }
  if (sky.pigments.empty()) fail(keyword, "a 'sky_sphere' needs a pigment");
  if (declaring) {
    *declaring = sky;
    return;
  }
  scene_.sky_sphere = sky;
}

void Parser::parse_global_settings(const Token& keyword) {
  expect_symbol("{", keyword);
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    if (t.is("assumed_gamma")) {
      const Token at = peek();
      const double g = parse_float();
      if (!(g > 0)) fail(at, "'assumed_gamma' must be positive");
      scene_.globals.assumed_gamma = g;
    } else if (t.is("max_trace_level")) {
      const Token at = peek();
      const double m = parse_float();
      if (!(m >= 1 && m <= 1e6)) fail(at, "'max_trace_level' must be at least 1");
      scene_.globals.max_trace_level = static_cast<int>(m);
    } else if (t.is("adc_bailout")) {
      const Token at = peek();
      const double a = parse_float();
      if (!(a >= 0 && a < 1)) fail(at, "'adc_bailout' must be in [0, 1)");
      scene_.globals.adc_bailout = a;
    } else if (t.is("ambient_light")) {
      scene_.globals.ambient_light = parse_color();
    } else if (t.is("irid_wavelength")) {
      const Token at = peek();
      const Color w = parse_color();
      if (!(w.r > 0 && w.g > 0 && w.b > 0)) fail(at, "'irid_wavelength' must be positive");
      scene_.globals.irid_wavelength = w;
    } else if (t.is("noise_generator")) {
      parse_noise_generator();
    } else if (t.is("number_of_waves")) {
      const Token at = peek();
      const double n = parse_float();
      if (!(n >= 1 && n <= 1000)) fail(at, "'number_of_waves' must be from 1 to 1000");
      const int count = static_cast<int>(n);
      if (first_wave_pattern_ && count != number_of_waves_) {
        std::string where = first_wave_pattern_->loc.prefix();
        where.resize(where.size() - 2);  // without the ": "
        fail(at, fmt::format("'number_of_waves {}' after a '{}' pattern made with {} waves (at "
                             "{}); it holds for the whole scene, so give it before the first "
                             "waves or ripples pattern",
                             count, first_wave_pattern_->text, number_of_waves_, where));
      }
      number_of_waves_ = count;
    } else if (t.is("hf_gray_16")) {
      // POV-Ray 3.7 ignores it here (16-bit grey output is its +FNg option): it changes no
      // pixel and no file.
      if (starts_expression(peek())) parse_float();
    } else if (t.is("radiosity")) {
      // A request for global illumination: the path model is nothing else, so its settings
      // (POV-Ray's sampling of the irradiance cache) have no meaning here and are skipped.
      scene_.globals.radiosity = t.loc;
      expect_symbol("{", t);
      for (int depth = 1; depth > 0;) {
        const Token b = next();
        if (b.kind == TokenKind::End) unterminated(t);
        if (b.is("{")) ++depth;
        if (b.is("}")) --depth;
      }
    } else {
      unexpected(t, "in 'global_settings'");
    }
  }
}

}  // namespace dispatcher::builtin
