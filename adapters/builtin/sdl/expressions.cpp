// Expressions: floats, vectors and colours, with POV-Ray's precedence and promotion rules.
#include "adapters/builtin/render/world.h"
#include "adapters/builtin/sdl/keywords.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/builtin/sdl/parser_internal.h"
#include "adapters/engine.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <numbers>

namespace dispatcher::builtin {

using namespace parser_internal;

// ---------------------------------------------------------------------------------------------
// Expressions. Precedence, lowest first: ?:, |, &, comparisons, + -, * /, unary, .member.
// Inside <...> comparisons are off (so '>' closes the vector), as in scene syntax, where
// "box { <0,0,0> <1,1,1> }" must read as two vectors; parentheses turn them back on.

Numeric Parser::parse_expression(bool in_vector) { return parse_ternary(in_vector); }

Numeric Parser::parse_ternary(bool in_vector) {
  Numeric c = parse_or(in_vector);
  if (!operator_peek().is("?")) return c;
  const Token q = raw_next();
  const bool cond = std::abs(to_float(c, q)) > kEpsilon;
  Numeric a = parse_ternary(in_vector);
  expect_symbol(":", q);
  Numeric b = parse_ternary(in_vector);
  return cond ? a : b;
}

Numeric Parser::parse_or(bool in_vector) {
  Numeric l = parse_and(in_vector);
  while (operator_peek().is("|")) {
    const Token op = raw_next();
    const Numeric r = parse_and(in_vector);
    l = make_float((std::abs(to_float(l, op)) > kEpsilon) ||
                   (std::abs(to_float(r, op)) > kEpsilon));
  }
  return l;
}

Numeric Parser::parse_and(bool in_vector) {
  Numeric l = parse_comparison(in_vector);
  while (operator_peek().is("&")) {
    const Token op = raw_next();
    const Numeric r = parse_comparison(in_vector);
    l = make_float((std::abs(to_float(l, op)) > kEpsilon) &&
                   (std::abs(to_float(r, op)) > kEpsilon));
  }
  return l;
}

Numeric Parser::parse_comparison(bool in_vector) {
  Numeric l = parse_additive();
  if (in_vector) return l;
  for (;;) {
    const Token& p = operator_peek();
    if (p.kind != TokenKind::Symbol) return l;
    const std::string s = p.text;
    if (s != "<" && s != "<=" && s != "=" && s != "!=" && s != ">=" && s != ">") return l;
    // Only numbers compare: after a vector, '<' starts the next one (`<1, 2> <3, 4>` in an
    // array's list without commas, as POV-Ray reads it).
    if (!l.is_float()) return l;
    const Token op = raw_next();
    const double a = to_float(l, op), b = to_float(parse_additive(), op);
    bool r = false;
    if (s == "<")
      r = a < b;
    else if (s == "<=")
      r = a <= b;
    else if (s == "=")
      r = std::abs(a - b) < kEpsilon;
    else if (s == "!=")
      r = std::abs(a - b) >= kEpsilon;
    else if (s == ">=")
      r = a >= b;
    else
      r = a > b;
    l = make_float(r ? 1 : 0);
  }
}

namespace {
// Componentwise arithmetic; a float applies to every component, a shorter vector is padded
// with zeros, and anything involving a colour is a colour (POV-Ray's promotion rules).
Numeric combine(const Numeric& l, const Numeric& r, char op) {
  Numeric out;
  out.color = l.color || r.color;
  out.size = out.color ? 5 : std::max(l.size, r.size);
  for (int i = 0; i < out.size; ++i) {
    const double a = l.is_float() ? l.c[0] : l.c[i];
    const double b = r.is_float() ? r.c[0] : r.c[i];
    switch (op) {
      case '+':
        out.c[i] = a + b;
        break;
      case '-':
        out.c[i] = a - b;
        break;
      case '*':
        out.c[i] = a * b;
        break;
      default:
        out.c[i] = a / b;
        break;
    }
  }
  return out;
}
}  // namespace

Numeric Parser::parse_additive() {
  Numeric l = parse_multiplicative();
  while (operator_peek().is("+") || raw_peek().is("-")) {
    const Token op = raw_next();
    l = combine(l, parse_multiplicative(), op.text[0]);
  }
  return l;
}

Numeric Parser::parse_multiplicative() {
  Numeric l = parse_unary();
  while (operator_peek().is("*") || raw_peek().is("/")) {
    const Token op = raw_next();
    const Numeric r = parse_unary();
    if (op.text[0] == '/') {
      const int n = r.is_float() ? 1 : (l.color || r.color ? 3 : r.size);
      for (int i = 0; i < n; ++i) {
        if (r.c[i] == 0) fail(op, "division by zero");
      }
    }
    l = combine(l, r, op.text[0]);
    for (int i = 0; i < l.size; ++i) {
      if (!std::isfinite(l.c[i]))
        fail(op, "the result of '" + op.text + "' is not a finite number");
    }
  }
  return l;
}

Numeric Parser::parse_unary() {
  if (injected_primary_) return parse_postfix();
  const Token& p = raw_peek();
  if (p.is("-")) {
    const Token op = raw_next();
    const NestingGuard guard(*this, op);
    Numeric v = parse_unary();
    for (double& c : v.c) c = -c;
    return v;
  }
  if (p.is("+")) {
    raw_next();
    return parse_unary();
  }
  if (p.is("!")) {
    const Token op = raw_next();
    return make_float(std::abs(to_float(parse_unary(), op)) > kEpsilon ? 0 : 1);
  }
  return parse_postfix();
}

Numeric Parser::parse_postfix() {
  Numeric v = parse_primary();
  while (operator_peek().is(".")) {
    const Token dot = raw_next();
    const Token m = raw_next();
    const int index = component_index(m);
    if (index < 0) {
      if (m.is("hf")) {
        v = make_float(height_field_value(v.c.data()));
        continue;
      }
      if (!m.is("gray") && !m.is("grey"))
        fail(m,
             "expected x, y, z, t, red, green, blue, filter, transmit, gray or hf after '.', "
             "found " +
                 m.describe());
      v = make_float(gray_value(v.c.data()));
      continue;
    }
    if (v.is_float() || index >= v.size) {
      fail(m, fmt::format("'.{}' needs a vector with at least {} components", m.text, index + 1));
    }
    v = make_float(v.c[index]);
  }
  return v;
}

Numeric Parser::parse_primary() {
  if (injected_primary_) {
    const Numeric n = *injected_primary_;
    injected_primary_.reset();
    return n;
  }
  const Token t = next();
  if (t.kind == TokenKind::Number) return make_float(t.number);
  if (t.is("(")) {
    const NestingGuard guard(*this, t);
    Numeric v = parse_expression(false);
    expect_symbol(")", t);
    return v;
  }
  if (t.is("<")) {
    const NestingGuard guard(*this, t);
    Numeric v;
    v.size = 0;
    for (;;) {
      const Token at = peek();
      const Numeric c = parse_expression(true);
      if (!c.is_float()) fail(at, "a vector's components must be numbers");
      if (v.size == 5) fail(at, "a vector has at most 5 components");
      v.c[v.size++] = c.c[0];
      // POV-Ray's commas between components are optional: `<4 0 0>` is `<4, 0, 0>` (and
      // `<4 -1>` is `<3>`, as the expression reads on).
      if (const Token& ahead = peek();
          !ahead.is(",") && !ahead.is(">") && starts_expression(ahead)) {
        continue;
      }
      const Token sep = next();
      if (sep.is(">")) break;
      if (!sep.is(",")) fail(sep, "expected ',' or '>' in a vector, found " + sep.describe());
      if (peek().is(">")) {  // a comma before the end, `<0.2, 0.1, 0.5,>`: POV-Ray reads it
        next();
        break;
      }
    }
    if (v.size < 2) fail(t, "a vector needs at least 2 components");
    return v;
  }
  if (t.kind != TokenKind::Word) {
    fail(t, "expected a number, vector or colour, found " + t.describe());
  }
  const std::string& w = t.text;
  if (w == "color" || w == "colour") return parse_color_body(t);
  if (is_color_keyword(w)) {
    lookahead_ = t;  // next() left it empty; the colour body reads the keyword again
    return parse_color_body(t);
  }
  if (w == "x") return make_vector(1, 0, 0);
  if (w == "y") return make_vector(0, 1, 0);
  if (w == "z") return make_vector(0, 0, 1);
  if (w == "t") {
    Numeric n;
    n.size = 4;
    n.c[3] = 1;
    return n;
  }
  if (w == "u" || w == "v") {
    Numeric n;
    n.size = 2;
    n.c[w == "u" ? 0 : 1] = 1;
    return n;
  }
  if (w == "version") return make_float(version_);
  if (auto b = builtins_.find(w); b != builtins_.end()) return make_float(b->second);
  if (is_function(w)) return parse_function(t);
  if (const Value* v = find(w)) {
    if (v->kind == Value::Kind::Numeric) return v->numeric;
    if (v->kind == Value::Kind::Function) {
      const std::shared_ptr<const Function> f = v->function;  // the call may redeclare it
      return call_declared_function(t, *f);
    }
    if (v->kind == Value::Kind::Unsupported) fail_unsupported(t, *v);
    fail(t, "'" + w + "' is " + kind_name(v->kind) + ", not a number, vector or colour");
  }
  unexpected(t, "in an expression");
}

Numeric Parser::parse_function(const Token& name) {
  const std::string& f = name.text;
  expect_symbol("(", name);
  if (f == "defined") {
    const Token id = raw_next();
    expect_symbol(")", name);
    return make_float(id.kind == TokenKind::Word && find(id.text) ? 1 : 0);
  }
  if (f == "strlen" || f == "val" || f == "asc" || f == "strcmp") {
    const std::string a = parse_string_expression();
    double r = 0;
    if (f == "strcmp") {
      expect_symbol(",", name);
      const std::string b = parse_string_expression();
      r = a < b ? -1 : a > b ? 1 : 0;  // POV-Ray returns the sign's direction; scenes test it
    } else if (f == "strlen") {
      r = double(a.size());
    } else if (f == "asc") {
      r = a.empty() ? 0 : static_cast<unsigned char>(a[0]);
    } else {  // val: the number at the start of the string, 0 when there is none (as atof)
      r = std::strtod(a.c_str(), nullptr);
    }
    expect_symbol(")", name);
    return make_float(r);
  }
  if (f == "dimensions" || f == "dimension_size") {
    const Token id = next();
    const Value* v = find_of_kind(id, Value::Kind::Array);
    if (!v) fail(id, fmt::format("'{}' takes an array, found {}", f, id.describe()));
    int n = int(v->array->sizes.size());
    if (f == "dimension_size") {
      expect_symbol(",", id);
      const Token at = peek();
      const double k = parse_float();
      if (!(k >= 1 && k <= n))
        fail(at, fmt::format("'{}' has dimensions 1 to {}, not {}", id.text, n, k));
      n = v->array->sizes[static_cast<std::size_t>(k) - 1];
    }
    expect_symbol(")", name);
    return make_float(n);
  }
  if (f == "min_extent" || f == "max_extent") {
    // The corners of the object's bounding box: the engine's own bounds of its primitives in
    // the world (POV-Ray's are boxes too; for an unbounded object +-1e10, as POV-Ray's).
    const Token id = next();
    const Value* v = find_of_kind(id, Value::Kind::Object);
    if (!v) fail(id, fmt::format("'{}' takes an object identifier, found {}", f, id.describe()));
    expect_symbol(")", name);
    const Bounds b = object_bounds(*v->object);
    constexpr double kHuge = 1e10;
    auto clampv = [&](double x) { return std::isfinite(x) ? x : (x < 0 ? -kHuge : kHuge); };
    const Vec3 c = f == "min_extent" ? b.lo : b.hi;
    if (!(b.lo.x <= b.hi.x)) return make_vector(0, 0, 0);  // nothing to bound
    return make_vector(clampv(c.x), clampv(c.y), clampv(c.z));
  }
  if (f == "trace") return parse_trace(name);
  if (f == "rand") {
    // rand(S): the next number in [0, 1] of the stream S that seed() made, which it advances.
    // The generator is our own (a 32-bit linear congruential one), not POV-Ray's: scenes
    // that place things at random place them elsewhere than POV-Ray does.
    const Token id = next();
    Value* stream = find_of_kind(id, Value::Kind::Numeric);
    if (!stream || !stream->numeric.is_float()) {
      fail(id, "'rand' needs a stream made by seed(), found " + id.describe());
    }
    expect_symbol(")", name);
    if (!scene_.rand) scene_.rand = name.loc;
    const auto state = static_cast<std::uint32_t>(
        static_cast<std::uint64_t>(std::abs(stream->numeric.c[0])) * 1664525u + 1013904223u);
    stream->numeric.c[0] = state;
    return make_float(state / 4294967295.0);
  }
  std::vector<Numeric> args;
  std::vector<Token> where;
  if (!peek().is(")")) {
    for (;;) {
      where.push_back(peek());
      args.push_back(parse_expression(false));
      if (!peek().is(",")) break;
      next();
    }
  }
  expect_symbol(")", name);
  auto arity = [&](std::size_t lo, std::size_t hi) {
    if (args.size() < lo || args.size() > hi) {
      fail(name, fmt::format("'{}' takes {}{} argument{}, got {}", f, lo,
                             lo == hi ? "" : " or more", hi == 1 ? "" : "s", args.size()));
    }
  };
  auto num = [&](std::size_t i) { return to_float(args[i], where[i]); };
  auto vec = [&](std::size_t i) {
    const Numeric& a = args[i];
    if (a.is_float()) return Vec3(a.c[0]);
    return Vec3(a.c[0], a.c[1], a.c[2]);
  };
  auto finite = [&](double r) {
    if (!std::isfinite(r)) fail(name, "'" + f + "' gives no finite result for these arguments");
    return make_float(r);
  };
  auto from_vec = [&](Vec3 v) {
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) {
      fail(name, "'" + f + "' gives no finite result for these arguments");
    }
    return make_vector(v.x, v.y, v.z);
  };
  const double deg = std::numbers::pi / 180;
  if (f == "min" || f == "max") {
    arity(1, 64);
    double r = num(0);
    for (std::size_t i = 1; i < args.size(); ++i)
      r = f == "min" ? std::min(r, num(i)) : std::max(r, num(i));
    return make_float(r);
  }
  if (f == "select") {
    arity(3, 4);
    const double a = num(0);
    if (args.size() == 3) return a < 0 ? args[1] : args[2];
    return a < 0 ? args[1] : (a == 0 ? args[2] : args[3]);
  }
  if (f == "pow" || f == "atan2" || f == "mod" || f == "div") {
    arity(2, 2);
    const double a = num(0), b = num(1);
    if ((f == "mod" || f == "div") && b == 0) fail(name, "'" + f + "' by zero");
    if (f == "pow") return finite(std::pow(a, b));
    if (f == "atan2") return finite(std::atan2(a, b));
    if (f == "mod") return finite(std::fmod(a, b));
    return finite(std::trunc(a / b));
  }
  if (f == "vdot" || f == "vcross") {
    arity(2, 2);
    if (f == "vdot") return finite(dot(vec(0), vec(1)));
    return from_vec(cross(vec(0), vec(1)));
  }
  if (f == "vrotate") {
    arity(2, 2);
    return from_vec(Transform::rotate(vec(1)).vector(vec(0)));
  }
  if (f == "vaxis_rotate") {
    arity(3, 3);
    const Vec3 axis = vec(1);
    if (length(axis) == 0) fail(name, "'vaxis_rotate' about a zero axis");
    return from_vec(Transform::rotate_about(axis, num(2)).vector(vec(0)));
  }
  arity(1, 1);
  if (f == "vlength") return finite(length(vec(0)));
  if (f == "vnormalize") {
    const Vec3 v = vec(0);
    if (length(v) == 0) fail(name, "'vnormalize' of a zero vector");
    return from_vec(normalize(v));
  }
  const double a = num(0);
  if (f == "seed") {
    // A stream's state: the seed mixed, so nearby seeds start far apart.
    std::uint32_t h = static_cast<std::uint32_t>(static_cast<std::int64_t>(std::floor(a)));
    h = (h ^ 61u) ^ (h >> 16);
    h *= 9u;
    h ^= h >> 4;
    h *= 0x27d4eb2du;
    h ^= h >> 15;
    return make_float(h);
  }
  if (f == "sqrt") {
    if (a < 0) fail(name, "'sqrt' of a negative number");
    return make_float(std::sqrt(a));
  }
  if (f == "abs") return make_float(std::abs(a));
  if (f == "sqr") return finite(a * a);
  if (f == "sinh") return finite(std::sinh(a));
  if (f == "cosh") return finite(std::cosh(a));
  if (f == "tanh") return make_float(std::tanh(a));
  if (f == "asinh") return finite(std::asinh(a));
  if (f == "acosh") return finite(std::acosh(a));
  if (f == "atanh") return finite(std::atanh(a));
  if (f == "sin") return make_float(std::sin(a));
  if (f == "cos") return make_float(std::cos(a));
  if (f == "tan") return finite(std::tan(a));
  if (f == "asin") return finite(std::asin(a));
  if (f == "acos") return finite(std::acos(a));
  if (f == "atan") return finite(std::atan(a));
  if (f == "radians") return make_float(a * deg);
  if (f == "degrees") return make_float(a / deg);
  if (f == "floor") return make_float(std::floor(a));
  if (f == "ceil") return make_float(std::ceil(a));
  if (f == "int") return make_float(std::trunc(a));
  if (f == "exp") return finite(std::exp(a));
  if (f == "ln") return finite(std::log(a));
  return finite(std::log10(a));  // log
}

// A colour: keywords (rgb, rgbf, rgbt, rgbft, red, green, blue, filter, transmit) and at most
// one leading colour expression, in any order, as after POV-Ray's `color`.
Numeric Parser::parse_color_body(const Token& start) {
  Numeric c;
  c.size = 5;
  c.color = true;
  bool any = false;
  bool whole = false;  // a whole colour was given (rgb..., or an expression): another one ends it
  for (;;) {
    // raw_peek: a directive ends the colour ("#declare C = color Red #declare ...").
    const Token& p = raw_peek();
    if (p.kind == TokenKind::Directive && !any) {  // color #if (A) Red #else Blue #end
      const Token d = raw_next();
      directive(d);
      continue;
    }
    if (p.kind == TokenKind::Word &&
        (p.text == "rgb" || p.text == "rgbf" || p.text == "rgbt" || p.text == "rgbft" ||
         p.text == "srgb" || p.text == "srgbf" || p.text == "srgbt" || p.text == "srgbft")) {
      if (whole) break;  // "checker rgb 0.9 rgb 0.2" is two colours
      whole = true;
      const Token k = raw_next();
      const Numeric v = parse_additive();
      const bool srgb = k.text[0] == 's';
      const std::string base = srgb ? k.text.substr(1) : k.text;
      const int need = base == "rgb" ? 3 : (base == "rgbft" ? 5 : 4);
      if (!v.is_float() && v.size < need && !v.color) {
        fail(k, fmt::format("'{}' needs a vector with {} components", k.text, need));
      }
      auto comp = [&](int i) { return v.is_float() ? v.c[0] : v.c[i]; };
      // srgb: the components are sRGB-encoded; POV-Ray converts them to its working space
      // (linear for assumed_gamma 1, the usual case; otherwise encoded with assumed_gamma).
      auto channel = [&](int i) {
        double x = comp(i);
        if (!srgb) return x;
        x = x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4);
        const double g = scene_.globals.assumed_gamma.value_or(1.0);
        return g == 1 || x <= 0 ? x : std::pow(x, 1 / g);
      };
      c.c[0] = channel(0);
      c.c[1] = channel(1);
      c.c[2] = channel(2);
      if (base == "rgbf") c.c[3] = comp(3);
      if (base == "rgbt") c.c[4] = comp(3);
      if (base == "rgbft") {
        c.c[3] = comp(3);
        c.c[4] = comp(4);
      }
    } else if (p.kind == TokenKind::Word &&
               (p.text == "red" || p.text == "green" || p.text == "blue" || p.text == "filter" ||
                p.text == "transmit")) {
      const Token k = raw_next();
      const double v = to_float(parse_additive(), k);
      const int i = k.text == "red"      ? 0
                    : k.text == "green"  ? 1
                    : k.text == "blue"   ? 2
                    : k.text == "filter" ? 3
                                         : 4;
      c.c[i] = v;
    } else if (!any && p.kind != TokenKind::Directive && starts_expression(p)) {
      whole = true;
      const Token at = p;
      const Numeric e = parse_additive();
      if (e.color) {
        c = e;
      } else if (e.is_float()) {
        c.c.fill(e.c[0]);  // POV-Ray promotes a float to all five components
      } else if (e.size >= 3) {
        c.c = {e.c[0], e.c[1], e.c[2], e.size >= 4 ? e.c[3] : 0, e.size >= 5 ? e.c[4] : 0};
      } else {
        fail(at, "a colour needs at least 3 components");
      }
    } else {
      break;
    }
    any = true;
  }
  if (!any) {
    const Token& p = raw_peek();
    fail(p, "expected a colour after " + start.describe() + ", found " + p.describe());
  }
  return c;
}

Numeric Parser::parse_color_expression() {
  const Token start = peek();
  if (start.is("color") || start.is("colour")) next();
  return parse_color_body(start);
}

bool Parser::starts_string(const Token& t) {
  return t.kind == TokenKind::String || t.is("concat") || t.is("str") || t.is("chr") ||
         t.is("substr") || t.is("strupr") || t.is("strlwr") || find_of_kind(t, Value::Kind::String);
}

bool Parser::starts_color(const Token& t) const {
  return t.kind == TokenKind::Word && is_color_keyword(t.text);
}

bool Parser::starts_expression(const Token& t) {
  if (t.kind == TokenKind::Number) return true;
  if (t.kind == TokenKind::Symbol) {
    return t.text == "<" || t.text == "(" || t.text == "-" || t.text == "+" || t.text == "!";
  }
  if (t.kind != TokenKind::Word) return false;
  const std::string& w = t.text;
  if (w == "x" || w == "y" || w == "z" || w == "t" || w == "u" || w == "v" || w == "version" ||
      builtins_.count(w) || is_function(w) || is_color_keyword(w)) {
    return true;
  }
  const Value* v = find(w);
  // An array's name, seen before its `[i]` is read (raw_peek), may stand for a number.
  return v && (v->kind == Value::Kind::Numeric || v->kind == Value::Kind::Macro ||
               v->kind == Value::Kind::Array || v->kind == Value::Kind::Function);
}

double Parser::to_float(const Numeric& n, const Token& at) const {
  if (!n.is_float()) {
    fail(at, std::string("expected a number, found a ") + (n.color ? "colour" : "vector"));
  }
  return n.c[0];
}

double Parser::parse_float() {
  const Token at = peek();
  const Numeric n = parse_expression(true);
  if (!n.is_float()) {
    fail(at, std::string("expected a number, found a ") + (n.color ? "colour" : "vector"));
  }
  return n.c[0];
}

Vec3 Parser::parse_vector() {
  const Numeric n = parse_expression(true);
  if (n.is_float()) return Vec3(n.c[0]);  // POV-Ray promotes a float to <f, f, f>
  return {n.c[0], n.c[1], n.c[2]};
}

Vec3 Parser::uv_vector() {
  const Vec3 v = parse_vector();
  return {v.x, v.y, 0};
}

Color Parser::parse_color() {
  const Numeric c = parse_color_expression();
  return {c.c[0], c.c[1], c.c[2]};
}

RGBFT Parser::parse_rgbft() {
  const Numeric c = parse_color_expression();
  return {{c.c[0], c.c[1], c.c[2]}, c.c[3], c.c[4]};
}

}  // namespace dispatcher::builtin
