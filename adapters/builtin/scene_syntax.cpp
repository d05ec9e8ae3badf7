// Scene syntax: camera, lights, objects and their modifiers, textures, global settings.
// Expressions and directives are in expressions.cpp and parser.cpp.
#include <cmath>

#include "adapters/builtin/keywords.h"
#include "adapters/builtin/parser.h"
#include "adapters/builtin/parser_internal.h"
#include "adapters/engine.h"

namespace dispatcher::builtin {

using namespace parser_internal;

namespace {

bool is_object_keyword(const Token& t) {
  return t.is("sphere") || t.is("plane") || t.is("box") || t.is("triangle") || t.is("union") ||
         t.is("object");
}

}  // namespace

void Parser::unexpected(const Token& t, const std::string& where) const {
  if (t.kind == TokenKind::End) fail(t, "unexpected end of file " + where);
  if (t.kind == TokenKind::Word) {
    const std::string q = "'" + t.text + "'";
    if (is_subset_keyword(t.text)) fail(t, q + " cannot appear " + where);
    if (is_povray_keyword(t.text)) fail(t, q + outside_subset());
    if (const Value* v = find(t.text)) {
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
  } else if (t.is("global_settings")) {
    parse_global_settings(t);
  } else {
    unexpected(t, "at the top level of the scene");
  }
}

ObjectNode Parser::parse_object(const Token& keyword) {
  const NestingGuard guard(*this, keyword);
  ObjectNode o;
  o.loc = keyword.loc;
  expect_symbol("{", keyword);
  const std::string& k = keyword.text;
  if (k == "sphere") {
    o.kind = ObjectNode::Kind::Sphere;
    o.a = parse_vector();
    skip_comma();
    const Token at = peek();
    o.radius = parse_float();
    if (!(o.radius > 0)) fail(at, "a sphere's radius must be positive");
  } else if (k == "plane") {
    o.kind = ObjectNode::Kind::Plane;
    const Token at = peek();
    const Vec3 n = parse_vector();
    if (length(n) < 1e-12) fail(at, "a plane's normal must not be zero");
    o.a = normalize(n);
    skip_comma();
    o.radius = parse_float();
  } else if (k == "box") {
    o.kind = ObjectNode::Kind::Box;
    o.a = parse_vector();
    skip_comma();
    o.b = parse_vector();
  } else if (k == "triangle") {
    o.kind = ObjectNode::Kind::Triangle;
    o.a = parse_vector();
    skip_comma();
    o.b = parse_vector();
    skip_comma();
    o.c = parse_vector();
  } else if (k == "union") {
    o.kind = ObjectNode::Kind::Union;
  } else {  // object { Identifier modifiers }
    const Token id = next();
    const Value* v = find_of_kind(id, Value::Kind::Object);
    if (!v) {
      if (id.kind == TokenKind::Word && is_object_keyword(id)) {
        fail(id, "'object' takes a declared object identifier; write the " + id.describe() +
                     " directly instead");
      }
      if (id.kind == TokenKind::Word && !find(id.text) && !is_povray_keyword(id.text)) {
        fail(id, "unknown identifier '" + id.text + "' in 'object' (missing #declare?)");
      }
      fail(id, "expected a declared object identifier after 'object', found " + id.describe());
    }
    const SourceLocation loc = o.loc;
    o = *v->object;
    o.loc = loc;
  }
  parse_object_modifiers(o, keyword);
  return o;
}

void Parser::parse_object_modifiers(ObjectNode& o, const Token& keyword) {
  const bool is_union = keyword.is("union");
  const std::string where = "in " + keyword.describe();
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    if (t.is("translate")) {
      o.transform = Transform::translate(parse_vector()) * o.transform;
    } else if (t.is("rotate")) {
      o.transform = Transform::rotate(parse_vector()) * o.transform;
    } else if (t.is("scale")) {
      const Token at = peek();
      const Vec3 s = parse_vector();
      if (s.x == 0 || s.y == 0 || s.z == 0) fail(at, "'scale' by zero");
      o.transform = Transform::scale(s) * o.transform;
    } else if (t.is("pigment")) {
      if (!o.texture) o.texture = Texture{};
      parse_pigment(o.texture->pigment, t);
    } else if (t.is("finish")) {
      if (!o.texture) o.texture = Texture{};
      parse_finish(o.texture->finish, t);
    } else if (t.is("texture")) {
      Texture tex;
      parse_texture(tex, t);
      o.texture = tex;
    } else if (t.is("interior")) {
      if (!o.interior) o.interior = Interior{};
      parse_interior(*o.interior, t);
    } else if (t.is("no_shadow")) {
      o.no_shadow = true;
    } else if (is_union && is_object_keyword(t)) {
      o.children.push_back(parse_object(t));
    } else {
      unexpected(t, where);
    }
  }
}

void Parser::parse_pigment(Pigment& p, const Token& keyword) {
  expect_symbol("{", keyword);
  for (;;) {
    const Token t = peek();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) {
      next();
      return;
    }
    if (const Value* v = find_of_kind(t, Value::Kind::Pigment)) {
      next();
      p = v->pigment;
    } else if (starts_color(t) || starts_expression(t)) {
      const Numeric c = parse_color_expression();
      p.rgb = {c.c[0], c.c[1], c.c[2]};
      p.filter = c.c[3];
      p.transmit = c.c[4];
    } else {
      unexpected(next(), "in 'pigment' (the subset has uniform colours only)");
    }
  }
}

void Parser::parse_finish(Finish& f, const Token& keyword) {
  expect_symbol("{", keyword);
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    if (const Value* v = find_of_kind(t, Value::Kind::Finish)) {
      f = v->finish;
    } else if (t.is("ambient")) {
      f.ambient = parse_color();
    } else if (t.is("diffuse")) {
      f.diffuse = parse_float();
    } else if (t.is("phong")) {
      f.phong = parse_float();
    } else if (t.is("phong_size")) {
      const Token at = peek();
      f.phong_size = parse_float();
      if (!(f.phong_size > 0)) fail(at, "'phong_size' must be positive");
    } else if (t.is("reflection")) {
      if (peek().is("{")) {
        next();
        f.reflection = parse_color();
        const Token u = next();
        if (u.is(",")) {
          fail(u, "variable reflection (a minimum and a maximum)" + std::string(outside_subset()));
        }
        if (!u.is("}")) unexpected(u, "in 'reflection'");
      } else {
        f.reflection = parse_color();
      }
    } else if (t.is("emission")) {
      f.emission = parse_color();
    } else if (t.is("conserve_energy")) {
      // Accepted: the built-in mix of reflection and diffuse always conserves energy.
    } else {
      unexpected(t, "in 'finish'");
    }
  }
}

void Parser::parse_texture(Texture& tex, const Token& keyword) {
  expect_symbol("{", keyword);
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    if (const Value* v = find_of_kind(t, Value::Kind::Texture)) {
      tex = v->texture;
    } else if (t.is("pigment")) {
      parse_pigment(tex.pigment, t);
    } else if (t.is("finish")) {
      parse_finish(tex.finish, t);
    } else {
      unexpected(t, "in 'texture'");
    }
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
    } else {
      unexpected(t, "in 'interior'");
    }
  }
}

void Parser::parse_camera(CameraSpec& c, const Token& keyword) {
  expect_symbol("{", keyword);
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    if (const Value* v = find_of_kind(t, Value::Kind::Camera)) {
      c = v->camera;
    } else if (t.is("perspective")) {
      // the only camera type in the subset
    } else if (t.is("location")) {
      c.location = parse_vector();
    } else if (t.is("look_at")) {
      c.look_at = parse_vector();
    } else if (t.is("right")) {
      c.right = parse_vector();
    } else if (t.is("up")) {
      c.up = parse_vector();
    } else if (t.is("direction")) {
      c.direction = parse_vector();
    } else if (t.is("sky")) {
      c.sky = parse_vector();
    } else if (t.is("angle")) {
      const Token at = peek();
      const double a = parse_float();
      if (!(a > 0 && a < 180)) fail(at, "the camera 'angle' must be between 0 and 180 degrees");
      c.angle = a;
    } else if (t.is("aperture")) {
      const Token at = peek();
      c.aperture = parse_float();
      if (c.aperture < 0) fail(at, "'aperture' must not be negative");
    } else if (t.is("focal_point")) {
      c.focal_point = parse_vector();
    } else if (t.is("blur_samples")) {
      c.blur_samples = static_cast<int>(parse_float());
      if (peek().is(",")) {  // blur_samples min, max
        next();
        parse_float();
      }
    } else if (t.is("translate")) {
      c.transform = Transform::translate(parse_vector()) * c.transform;
    } else if (t.is("rotate")) {
      c.transform = Transform::rotate(parse_vector()) * c.transform;
    } else {
      unexpected(t, "in 'camera'");
    }
  }
}

void Parser::parse_light(const Token& keyword) {
  expect_symbol("{", keyword);
  LightSpec l;
  l.position = parse_vector();
  skip_comma();
  bool has_color = false;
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
    if (t.is("translate")) {
      l.position = Transform::translate(parse_vector()).point(l.position);
    } else if (t.is("rotate")) {
      l.position = Transform::rotate(parse_vector()).point(l.position);
    } else if (t.is("scale")) {
      l.position = Transform::scale(parse_vector()).point(l.position);
    } else if (t.is("fade_distance")) {
      l.fade_distance = parse_float();
    } else if (t.is("fade_power")) {
      l.fade_power = parse_float();
    } else if (t.is("shadowless")) {
      l.shadowless = true;
    } else {
      unexpected(t, "in 'light_source'");
    }
  }
  if (!has_color) fail(keyword, "a 'light_source' needs a colour after its position");
  scene_.lights.push_back(l);
}

void Parser::parse_background(const Token& keyword) {
  expect_symbol("{", keyword);
  scene_.background = parse_color();
  const Token t = next();
  if (t.kind == TokenKind::End) unterminated(keyword);
  if (!t.is("}")) unexpected(t, "in 'background'");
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
    } else if (t.is("ambient_light")) {
      scene_.globals.ambient_light = parse_color();
    } else {
      unexpected(t, "in 'global_settings'");
    }
  }
}

}  // namespace dispatcher::builtin
