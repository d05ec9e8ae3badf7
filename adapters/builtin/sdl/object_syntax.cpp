// Object syntax: shapes, CSG, meshes, object { Identifier }, and the object modifiers.
#include "adapters/builtin/sdl/keywords.h"
#include "adapters/builtin/sdl/limits.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/builtin/sdl/parser_internal.h"
#include "adapters/engine.h"

#include <fmt/format.h>

#include <cmath>

namespace dispatcher::builtin {

using namespace parser_internal;

bool Parser::is_object_keyword(const Token& t) {
  static const char* const words[] = {
      "sphere",         "plane",        "box",          "triangle", "smooth_triangle", "cylinder",
      "cone",           "disc",         "torus",        "mesh",     "mesh2",           "union",
      "merge",          "intersection", "difference",   "object",   "quadric",         "cubic",
      "quartic",        "poly",         "text",         "prism",    "lathe",           "sor",
      "superellipsoid", "blob",         "height_field", "polygon",  "isosurface"};
  // Shapes read by their own syntax files.
  static const char* const more[] = {"julia_fractal", "bicubic_patch"};
  if (t.kind != TokenKind::Word) return false;
  for (const char* w : more)
    if (t.text == w) return true;
  for (const char* w : words)
    if (t.text == w) return true;
  return false;
}

// Transforms move an object and the textures it already has (those given later are not
// moved: POV-Ray's rule).
void Parser::apply_transform(ObjectNode& o, const Transform& t) {
  o.transform = t * o.transform;
  if (o.texture) o.texture->transform_by(t, true);
  if (o.interior)
    for (MediaSpec& m : o.interior->media) m.transform_by(t);
  if (o.interior_texture) o.interior_texture->transform_by(t, true);
}

void Parser::check_uv_shapes(const ObjectNode& o, bool inherited_uv) const {
  if (!(o.texture ? o.texture->uses_uv() : inherited_uv)) return;
  if (o.is_csg()) {
    for (const ObjectNode& child : o.children) check_uv_shapes(child, true);
    return;
  }
  if (o.kind == ObjectNode::Kind::Sphere || o.kind == ObjectNode::Kind::Mesh) return;
  const char* shape = "this shape";
  switch (o.kind) {
    case ObjectNode::Kind::Box:
      shape = "a box";
      break;
    case ObjectNode::Kind::Plane:
      shape = "a plane";
      break;
    case ObjectNode::Kind::Torus:
      shape = "a torus";
      break;
    case ObjectNode::Kind::Lathe:
      shape = "a lathe";
      break;
    case ObjectNode::Kind::Sor:
      shape = "a sor";
      break;
    default:
      break;
  }
  throw Error(o.loc.prefix() + "uv_mapping on " + shape +
              " (the built-in engine has uv coordinates for sphere, mesh and mesh2 only)" +
              outside_subset());
}

ObjectNode Parser::parse_object(const Token& keyword) {
  const NestingGuard guard(*this, keyword);
  if (++primitives_ > limits.objects) {
    fail(keyword,
         fmt::format("the scene has more than {} objects (the limit; a runaway loop or macro?)",
                     limits.objects));
  }
  ObjectNode o;
  o.loc = keyword.loc;
  expect_symbol("{", keyword);
  const std::string& k = keyword.text;
  auto positive = [&](const char* what) {
    const Token at = peek();
    const double v = parse_float();
    if (!(v > 0)) fail(at, std::string(what) + " must be positive");
    return v;
  };
  if (k == "sphere") {
    o.kind = ObjectNode::Kind::Sphere;
    o.a = parse_vector();
    skip_comma();
    o.radius = positive("a sphere's radius");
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
  } else if (k == "smooth_triangle") {
    o.kind = ObjectNode::Kind::SmoothTriangle;
    Vec3* v[6] = {&o.a, &o.na, &o.b, &o.nb, &o.c, &o.nc};
    for (int i = 0; i < 6; ++i) {
      *v[i] = parse_vector();
      if (i < 5) skip_comma();
    }
  } else if (k == "cylinder") {
    o.kind = ObjectNode::Kind::Cylinder;
    const Token at = peek();
    o.a = parse_vector();
    skip_comma();
    o.b = parse_vector();
    skip_comma();
    o.radius = positive("a cylinder's radius");
    if (length(o.b - o.a) < 1e-12) fail(at, "a cylinder's two end points must differ");
  } else if (k == "cone") {
    o.kind = ObjectNode::Kind::Cone;
    const Token at = peek();
    o.a = parse_vector();
    skip_comma();
    o.radius = parse_float();
    skip_comma();
    o.b = parse_vector();
    skip_comma();
    o.radius2 = parse_float();
    if (length(o.b - o.a) < 1e-12) fail(at, "a cone's two end points must differ");
    if (o.radius < 0 || o.radius2 < 0 || (o.radius == 0 && o.radius2 == 0)) {
      fail(at, "a cone's radii must not be negative, and not both zero");
    }
  } else if (k == "disc") {
    o.kind = ObjectNode::Kind::Disc;
    o.a = parse_vector();
    skip_comma();
    const Token at = peek();
    const Vec3 n = parse_vector();
    if (length(n) < 1e-12) fail(at, "a disc's normal must not be zero");
    o.b = normalize(n);
    skip_comma();
    o.radius = positive("a disc's radius");
    if (peek().is(",")) next();
    if (starts_expression(peek())) {
      const Token hat = peek();
      o.radius2 = parse_float();
      if (o.radius2 < 0 || o.radius2 >= o.radius)
        fail(hat, "a disc's hole must be smaller than the disc");
    }
  } else if (k == "torus") {
    o.kind = ObjectNode::Kind::Torus;
    o.radius = positive("a torus's major radius");
    skip_comma();
    o.radius2 = positive("a torus's minor radius");
  } else if (k == "quadric") {
    // A x^2 + B y^2 + C z^2 + D xy + E xz + F yz + G x + H y + I z + J = 0.
    const Vec3 abc = parse_vector();
    skip_comma();
    const Vec3 def = parse_vector();
    skip_comma();
    const Vec3 ghi = parse_vector();
    skip_comma();
    const double j = parse_float();
    o.kind = ObjectNode::Kind::Poly;
    o.poly = std::make_shared<const Polynomial>(Polynomial::from_pov(
        2, {abc.x, def.x, def.y, ghi.x, abc.y, def.z, ghi.y, abc.z, ghi.z, j}));
  } else if (k == "cubic" || k == "quartic" || k == "poly") {
    int order = k == "cubic" ? 3 : 4;
    if (k == "poly") {
      const Token at = peek();
      const double v = parse_float();
      if (!(v >= 2 && v <= kMaxPolyOrder && v == std::floor(v)))
        fail(at, "a 'poly' of order " + at.text + outside_subset() + " (it solves orders 2 to " +
                     std::to_string(kMaxPolyOrder) + ")");
      order = static_cast<int>(v);
      skip_comma();
    }
    o.kind = ObjectNode::Kind::Poly;
    o.poly = std::make_shared<const Polynomial>(
        Polynomial::from_pov(order, parse_number_list(keyword, poly_coefficient_count(order))));
  } else if (k == "prism") {
    parse_prism(o, keyword);
  } else if (k == "lathe") {
    parse_lathe(o, keyword);
  } else if (k == "sor") {
    parse_sor(o, keyword);
  } else if (k == "blob") {
    parse_blob(o, keyword);
  } else if (k == "height_field") {
    parse_height_field(o, keyword);
  } else if (k == "polygon") {
    parse_polygon(o, keyword);
  } else if (k == "superellipsoid") {
    // superellipsoid { <e, n> }: the east-west and the north-south exponent.
    o.kind = ObjectNode::Kind::Superellipsoid;
    const Token at = peek();
    const Vec3 v = parse_vector();
    if (!(v.x > 0 && v.y > 0)) fail(at, "a superellipsoid's two exponents must be positive");
    o.radius = v.x;
    o.radius2 = v.y;
  } else if (k == "isosurface") {
    // Its items are read with the modifiers, in any order among them.
    o.kind = ObjectNode::Kind::Isosurface;
    o.isosurface = std::make_shared<const IsosurfaceShape>();
    parse_object_modifiers(o, keyword);
    if (!o.isosurface->function) fail(keyword, "an isosurface needs a 'function { }'");
    return o;
  } else if (k == "bicubic_patch") {
    parse_bicubic_patch(o, keyword);
    return o;  // it reads the modifiers too (they follow the points)
  } else if (k == "julia_fractal") {
    parse_julia_fractal(o);
  } else if (k == "text") {
    parse_text(o, keyword);
  } else if (k == "mesh") {
    parse_mesh(o, keyword);
    return o;  // parse_mesh reads the modifiers too (they follow the triangles)
  } else if (k == "mesh2") {
    parse_mesh2(o, keyword);
    return o;
  } else if (k == "union") {
    o.kind = ObjectNode::Kind::Union;
  } else if (k == "merge") {
    o.kind = ObjectNode::Kind::Merge;
  } else if (k == "intersection") {
    o.kind = ObjectNode::Kind::Intersection;
  } else if (k == "difference") {
    o.kind = ObjectNode::Kind::Difference;
  } else {  // object { Identifier modifiers } or object { sphere { ... } modifiers }
    const Token id = next();
    const Value* v = find_of_kind(id, Value::Kind::Object);
    if (!v && is_object_keyword(id)) {
      const SourceLocation loc = o.loc;
      o = parse_object(id);
      o.loc = loc;
      parse_object_modifiers(o, keyword);
      return o;
    }
    if (!v) {
      if (const Value* u = find(id.text); u && u->kind == Value::Kind::Unsupported)
        fail_unsupported(id, *u);
      if (id.kind == TokenKind::Word && !find(id.text) && !is_povray_keyword(id.text)) {
        fail(id, "unknown identifier '" + id.text + "' in 'object' (missing #declare?)");
      }
      fail(id, "expected a declared object identifier after 'object', found " + id.describe());
    }
    // Every node of the declared tree is a new object of the scene.
    primitives_ += tree_size(*v->object).objects - 1;
    if (primitives_ > limits.objects) {
      fail(id,
           fmt::format("the scene has more than {} objects (the limit; a runaway loop or macro?)",
                       limits.objects));
    }
    const SourceLocation loc = o.loc;
    o = *v->object;
    o.loc = loc;
  }
  parse_object_modifiers(o, keyword);
  if (o.is_csg() && o.children.empty() && o.lights.empty()) {
    fail(keyword, "'" + k + "' needs at least one object inside");
  }
  return o;
}

void Parser::parse_object_modifiers(ObjectNode& o, const Token& keyword) {
  const bool is_csg = o.is_csg() && !keyword.is("object");
  const std::string where = "in " + keyword.describe();
  bool uv = false;  // the object's uv_mapping: its textures are all uv-mapped
  for (;;) {
    if (uv && o.texture) o.texture->set_uv_mapping();
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) {
      check_uv_shapes(o, false);
      return;
    }
    Transform tr;
    if (t.is("uv_mapping")) {
      if (o.texture) fail(t, "'uv_mapping' must come before the object's texture");
      uv = true;
    } else if (parse_transform_item(t, tr)) {
      apply_transform(o, tr);
    } else if (t.is("pigment")) {
      if (!o.texture) o.texture = default_texture_;
      // A pigment added later is not moved by the object's earlier transforms.
      parse_pigment(o.texture->pigment, t);
    } else if (t.is("finish")) {
      if (!o.texture) o.texture = default_texture_;
      parse_finish(o.texture->finish, t);
    } else if (t.is("normal")) {
      if (!o.texture) o.texture = default_texture_;
      if (!o.texture->normal) o.texture->normal = Normal{};
      parse_normal(*o.texture->normal, t);
    } else if (t.is("texture")) {
      // A texture given to an object that has one already (its own, or a declared object's)
      // goes on top of it, as in POV-Ray.
      Texture tex = default_texture_;
      parse_texture(tex, t);
      if (o.texture) layer_texture(tex, std::move(*o.texture), t);
      o.texture = std::move(tex);
    } else if (t.is("interior_texture")) {
      // Seen where a ray meets the surface from inside (a second one goes on top).
      Texture tex = default_texture_;
      parse_texture(tex, t);
      if (o.interior_texture) layer_texture(tex, std::move(*o.interior_texture), t);
      o.interior_texture = std::move(tex);
    } else if (t.is("interior")) {
      if (!o.interior) o.interior = Interior{};
      parse_interior(*o.interior, t);
    } else if (t.is("material")) {
      MaterialSpec m;
      parse_material(m, t);
      if (m.texture) o.texture = m.texture;
      if (m.interior) o.interior = m.interior;
    } else if (t.is("no_shadow")) {
      o.no_shadow = true;
    } else if (t.is("no_image")) {
      o.no_image = true;
    } else if (t.is("no_reflection")) {
      o.no_reflection = true;
    } else if (t.is("no_radiosity")) {
      o.no_radiosity = true;
    } else if (t.is("double_illuminate")) {
      o.double_illuminate = true;
    } else if (t.is("inverse")) {
      o.inverse = !o.inverse;
    } else if (t.is("radiosity")) {
      // radiosity { importance N }: only matters to radiosity, which the subset refuses.
      expect_symbol("{", t);
      for (;;) {
        const Token m = next();
        if (m.kind == TokenKind::End) unterminated(t);
        if (m.is("}")) break;
        if (!m.is("importance")) unexpected(m, "in an object's 'radiosity'");
        parse_float();
      }
    } else if (t.is("hollow")) {
      // Fog is seen only along rays outside objects, or inside hollow ones.
      o.hollow = !starts_expression(peek()) || std::abs(parse_float()) > kEpsilon;
    } else if (t.is("open") &&
               (o.kind == ObjectNode::Kind::Cylinder || o.kind == ObjectNode::Kind::Cone)) {
      o.open = true;
    } else if (t.is("open") && o.prism) {
      auto prism = std::make_shared<PrismShape>(*o.prism);
      prism->open = true;
      o.prism = std::move(prism);
    } else if (t.is("open") && o.sor) {
      auto sor = std::make_shared<SorShape>(*o.sor);
      sor->open = true;
      o.sor = std::move(sor);
    } else if (t.is("sturm") &&
               (o.kind == ObjectNode::Kind::Torus || o.kind == ObjectNode::Kind::Poly ||
                o.kind == ObjectNode::Kind::Prism || o.kind == ObjectNode::Kind::Lathe ||
                o.kind == ObjectNode::Kind::Sor || o.kind == ObjectNode::Kind::Blob)) {
      // These are always solved to full precision.
      if (starts_expression(peek())) parse_float();
    } else if (t.is("hierarchy") &&
               (o.kind == ObjectNode::Kind::Blob || o.kind == ObjectNode::Kind::HeightField)) {
      // A bounding hierarchy: only speed, which the built-in engine decides itself.
      if (starts_expression(peek())) parse_float();
    } else if (o.isosurface && parse_isosurface_item(o, t)) {
      // function, contained_by, threshold, accuracy, max_gradient, open, max_trace
    } else if (t.is("clipped_by") || t.is("bounded_by")) {
      parse_clip_list(o, t);
    } else if (is_csg && is_object_keyword(t)) {
      o.children.push_back(parse_object(t));
    } else if (is_csg && t.is("light_source")) {
      // A light inside a CSG moves with it; its looks_like shape is one of its children.
      ObjectNode light = parse_light_node(t);
      o.lights.push_back(light.lights.front());
      for (ObjectNode& shape : light.children) o.children.push_back(std::move(shape));
    } else {
      unexpected(t, where);
    }
  }
}

// clipped_by { objects } / bounded_by { objects }, and POV-Ray's shorthands
// clipped_by { bounded_by } (clip by the bound) and bounded_by { clipped_by } (a bound, which
// needs nothing). The objects are taken into the object's own frame.
void Parser::parse_clip_list(ObjectNode& o, const Token& keyword) {
  const bool clip = keyword.is("clipped_by");
  std::vector<ObjectNode>& list = clip ? o.clipped_by : o.bounded_by;
  expect_symbol("{", keyword);
  if (peek().is(clip ? "bounded_by" : "clipped_by")) {
    const Token other = next();
    expect_symbol("}", keyword);
    if (clip) {
      if (o.bounded_by.empty())
        fail(other, "'clipped_by { bounded_by }' before the object has a 'bounded_by'");
      o.clipped_by.insert(o.clipped_by.end(), o.bounded_by.begin(), o.bounded_by.end());
    }
    return;
  }
  const Transform to_object = o.transform.inverted();
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) break;
    if (!is_object_keyword(t)) unexpected(t, "in " + keyword.describe());
    ObjectNode c = parse_object(t);
    c.transform = to_object * c.transform;
    list.push_back(std::move(c));
  }
  if (list.empty()) fail(keyword, "'" + keyword.text + "' needs at least one object inside");
}

namespace {

// POV-Ray's spline keywords of prism and lathe.
struct SplineKeyword {
  const char* word;
  SplineType type;
};
constexpr SplineKeyword kSplineKeywords[] = {{"linear_spline", SplineType::Linear},
                                             {"quadratic_spline", SplineType::Quadratic},
                                             {"cubic_spline", SplineType::Cubic},
                                             {"bezier_spline", SplineType::Bezier}};

bool spline_type(const Token& t, SplineType& type) {
  for (const SplineKeyword& k : kSplineKeywords) {
    if (t.is(k.word)) {
      type = k.type;
      return true;
    }
  }
  return false;
}

const char* spline_name(SplineType type) {
  for (const SplineKeyword& k : kSplineKeywords)
    if (k.type == type) return k.word;
  return "";
}

// Two spline points POV-Ray takes for the same (closing a prism's outline).
bool same_point(Point2 a, Point2 b) {
  return std::abs(a.x - b.x) < 1e-10 && std::abs(a.y - b.y) < 1e-10;
}

std::string point_text(Point2 p) { return fmt::format("<{}, {}>", p.x, p.y); }

// The fewest points a prism or lathe of this spline type takes, and the step of their count.
int fewest_points(SplineType type, bool prism) {
  switch (type) {
    case SplineType::Linear:
      return prism ? 3 : 2;
    case SplineType::Quadratic:
      return prism ? 5 : 3;
    case SplineType::Cubic:
      return prism ? 6 : 4;
    case SplineType::Bezier:
      return 4;
  }
  return 2;
}

}  // namespace

bool parser_internal::degenerate(Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 n = cross(b - a, c - a);
  return dot(n, n) < 1e-20;
}

std::vector<Point2> Parser::parse_spline_points(const Token& keyword, std::vector<Token>& where) {
  const Token at = peek();
  const double count = parse_float();
  if (!(count >= 0 && count == std::floor(count)))
    fail(at, "a " + keyword.text + "'s number of points must be a whole number");
  if (count > static_cast<double>(limits.spline_points)) {
    fail(at, fmt::format("a {} of more than {} points (the limit)", keyword.text,
                         limits.spline_points));
  }
  const auto n = static_cast<std::size_t>(count);
  std::vector<Point2> points;
  for (std::size_t i = 0; i < n; ++i) {
    skip_comma();
    if (!starts_expression(peek())) {
      fail(peek(), fmt::format("the {}'s count says {} points, but after {} comes {}", keyword.text,
                               n, i, peek().describe()));
    }
    where.push_back(peek());
    const Vec3 v = parse_vector();
    points.push_back({v.x, v.y});
  }
  return points;
}

// prism { [linear_sweep | conic_sweep] [linear_spline | quadratic_spline | cubic_spline |
//         bezier_spline] height1, height2, n, <x, z>... [open] [sturm] modifiers }
// Each closed part of the outline ends on a point repeating its first one on the curve: for
// a linear spline the first point (an open last part is closed, as POV-Ray does), for a
// quadratic or cubic one the second (the first is a control point; a cubic part has one
// more control point after it); the Bezier segments of 4 points each join end to start.
void Parser::parse_prism(ObjectNode& o, const Token& keyword) {
  o.kind = ObjectNode::Kind::Prism;
  auto prism = std::make_shared<PrismShape>();
  SplineType type = SplineType::Linear;
  for (;;) {
    const Token t = peek();
    if (t.is("linear_sweep") || t.is("conic_sweep")) {
      prism->conic = t.is("conic_sweep");
    } else if (!spline_type(t, type)) {
      break;
    }
    next();
  }
  prism->height1 = parse_float();
  skip_comma();
  prism->height2 = parse_float();
  skip_comma();
  if (prism->height1 > prism->height2) std::swap(prism->height1, prism->height2);
  const Token count = peek();
  std::vector<Token> where;
  std::vector<Point2> p = parse_spline_points(keyword, where);
  const std::string kind = fmt::format("a prism with a {}", spline_name(type));
  const std::size_t fewest = static_cast<std::size_t>(fewest_points(type, true));
  if (p.size() < fewest)
    fail(count, fmt::format("{} needs at least {} points, not {}", kind, fewest, p.size()));
  const std::size_t span = static_cast<std::size_t>(spline_span(type));
  if (type == SplineType::Bezier) {
    if (p.size() % 4 != 0)
      fail(count, fmt::format("{} needs 4 points per segment, not {} in all", kind, p.size()));
    // Every segment's start ends another one (the outline's parts are closed).
    std::vector<bool> used(p.size() / 4, false);
    for (std::size_t i = 0; i < p.size(); i += 4) {
      prism->curve.add(spline_segment(type, &p[i]));
      bool joined = false;
      for (std::size_t j = 0; j < p.size() && !joined; j += 4) {
        if (!used[j / 4] && same_point(p[j + 3], p[i])) used[j / 4] = joined = true;
      }
      if (!joined) {
        fail(where[i], fmt::format("{} is not closed: no segment ends at {}, where the one "
                                   "starting here begins",
                                   kind, point_text(p[i])));
      }
    }
  } else {
    const std::size_t lead = type == SplineType::Linear ? 0 : 1;  // the first point on the curve
    const std::size_t trail = type == SplineType::Cubic ? 1 : 0;  // control points after it
    std::size_t start = 0, i = 0;
    while (i + span <= p.size()) {
      prism->curve.add(spline_segment(type, &p[i]));
      if (same_point(p[i + span - 1 - trail], p[start + lead])) {
        i += span;  // past the closing point (and a cubic's control point after it)
        start = i;
      } else {
        ++i;
      }
    }
    if (start < p.size()) {
      if (type == SplineType::Linear && p.size() - start >= 2) {
        const Point2 close[2] = {p.back(), p[start]};
        prism->curve.add(spline_segment(type, close));
      } else {
        fail(where[start], fmt::format("{} is not closed: the part starting here must end on "
                                       "its {} point {} again{}",
                                       kind, lead == 0 ? "first" : "second",
                                       point_text(p[std::min(start + lead, p.size() - 1)]),
                                       trail ? ", then one control point" : ""));
      }
    }
  }
  o.prism = std::move(prism);
}

// lathe { [linear_spline | quadratic_spline | cubic_spline | bezier_spline] n, <r, y>...
//         [sturm] modifiers }: the curve through the points turned about the y axis.
void Parser::parse_lathe(ObjectNode& o, const Token& keyword) {
  o.kind = ObjectNode::Kind::Lathe;
  SplineType type = SplineType::Linear;
  while (spline_type(peek(), type)) next();
  const Token count = peek();
  std::vector<Token> where;
  const std::vector<Point2> p = parse_spline_points(keyword, where);
  const std::string kind = fmt::format("a lathe with a {}", spline_name(type));
  const std::size_t fewest = static_cast<std::size_t>(fewest_points(type, false));
  if (p.size() < fewest)
    fail(count, fmt::format("{} needs at least {} points, not {}", kind, fewest, p.size()));
  if (type == SplineType::Bezier && p.size() % 4 != 0)
    fail(count, fmt::format("{} needs 4 points per segment, not {} in all", kind, p.size()));
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p[i].x < 0) fail(where[i], "a lathe's point must not have a negative radius (x)");
  auto lathe = std::make_shared<LatheShape>();
  const std::size_t span = static_cast<std::size_t>(spline_span(type));
  const std::size_t step = type == SplineType::Bezier ? 4 : 1;
  for (std::size_t i = 0; i + span <= p.size(); i += step)
    lathe->curve.add(spline_segment(type, &p[i]));
  o.lathe = std::move(lathe);
}

// sor { n, <r, y>... [open] [sturm] modifiers }: radius^2 a cubic in y between each two points
// from the second to the one but last, which must rise in y; the first and last points only
// set the slopes at the ends.
void Parser::parse_sor(ObjectNode& o, const Token& keyword) {
  o.kind = ObjectNode::Kind::Sor;
  const Token count = peek();
  std::vector<Token> where;
  const std::vector<Point2> p = parse_spline_points(keyword, where);
  if (p.size() < 4) fail(count, fmt::format("a sor needs at least 4 points, not {}", p.size()));
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i].x < 0) fail(where[i], "a sor's point must not have a negative radius (x)");
    if (i >= 2 && i + 1 < p.size() && !(p[i].y > p[i - 1].y)) {
      fail(where[i], fmt::format("a sor's points must rise in y from the second to the one but "
                                 "last: {} is not above {}",
                                 point_text(p[i]), point_text(p[i - 1])));
    }
  }
  if (std::abs(p[2].y - p[0].y) < 1e-10)
    fail(where[0], "a sor's first point must not be at the height of its third");
  if (std::abs(p[p.size() - 1].y - p[p.size() - 3].y) < 1e-10)
    fail(where.back(), "a sor's last point must not be at the height of the last but two");
  o.sor = std::make_shared<const SorShape>(SorShape::from_points(p, false));
}

// mesh { triangle { a, b, c [texture { T }] } smooth_triangle { ... } ... [inside_vector v]
//        modifiers }
void Parser::parse_mesh(ObjectNode& o, const Token& keyword) {
  o.kind = ObjectNode::Kind::Mesh;
  auto mesh = std::make_shared<MeshData>();
  for (;;) {
    const Token t = peek();
    if (!(t.is("triangle") || t.is("smooth_triangle") || t.is("inside_vector"))) break;
    next();
    if (t.is("inside_vector")) {
      parse_vector();  // only media and CSG care; a mesh has no inside in the subset
      continue;
    }
    const bool smooth = t.is("smooth_triangle");
    expect_symbol("{", t);
    Vec3 p[3], n[3];
    for (int i = 0; i < 3; ++i) {
      p[i] = parse_vector();
      skip_comma();
      if (smooth) {
        n[i] = parse_vector();
        skip_comma();
      }
    }
    int texture = -1;
    std::optional<std::array<Vec3, 3>> uv;
    for (;;) {
      const Token m = next();
      if (m.is("}")) break;
      if (m.is("uv_vectors")) {
        uv.emplace();
        for (Vec3& c : *uv) {
          skip_comma();
          c = uv_vector();
        }
      } else if (m.is("texture")) {
        Texture tex = default_texture_;
        parse_texture(tex, m);
        mesh->textures.push_back(tex);
        texture = static_cast<int>(mesh->textures.size() - 1);
      } else {
        unexpected(m, "in a mesh " + t.describe());
      }
    }
    if (degenerate(p[0], p[1], p[2])) continue;
    if (++triangles_ > limits.mesh_triangles) {
      fail(t, fmt::format("the scene has more than {} mesh triangles", limits.mesh_triangles));
    }
    MeshData::Triangle tri;
    for (int i = 0; i < 3; ++i) {
      tri.v[i] = static_cast<int>(mesh->vertices.size());
      mesh->vertices.push_back(p[i]);
      if (smooth) {
        tri.n[i] = static_cast<int>(mesh->normals.size());
        mesh->normals.push_back(length(n[i]) > 0 ? normalize(n[i]) : Vec3(1, 0, 0));
      }
      if (uv) {
        tri.uv[i] = static_cast<int>(mesh->uvs.size());
        mesh->uvs.push_back((*uv)[i]);
      }
    }
    tri.texture = texture;
    mesh->triangles.push_back(tri);
  }
  if (mesh->triangles.empty()) fail(keyword, "a mesh needs at least one triangle");
  o.mesh = std::move(mesh);
  parse_object_modifiers(o, keyword);
}

// mesh2 { vertex_vectors { n, v... } [normal_vectors { n, v... }] [uv_vectors { n, uv... }]
//         [texture_list { n, texture {...}... }] face_indices { n, <a,b,c> [, t [, t, t]]... }
//         [normal_indices { n, <a,b,c>... }] [uv_indices { ... }] [inside_vector v] modifiers }
void Parser::parse_mesh2(ObjectNode& o, const Token& keyword) {
  o.kind = ObjectNode::Kind::Mesh;
  auto mesh = std::make_shared<MeshData>();
  std::vector<std::array<int, 3>> faces, normal_faces, uv_faces;
  std::optional<Token> uv_indices;
  std::vector<int> face_textures;
  auto count = [&](const Token& block) {
    const Token at = peek();
    const double n = parse_float();
    if (!(n >= 0 && n <= static_cast<double>(limits.mesh_triangles) * 3)) {
      fail(at, "bad element count in '" + block.text + "'");
    }
    return static_cast<long long>(n);
  };
  auto index_vector = [&](const Token& block, std::array<int, 3>& out) {
    skip_comma();
    const Token at = peek();
    const Vec3 v = parse_vector();
    for (int i = 0; i < 3; ++i) {
      const double x = v[i];
      if (!(x >= 0 && x < 1e9) || x != std::floor(x)) {
        fail(at, "'" + block.text + "' needs non-negative whole numbers");
      }
      out[i] = static_cast<int>(x);
    }
  };
  for (;;) {
    const Token t = peek();
    if (t.is("vertex_vectors") || t.is("normal_vectors") || t.is("uv_vectors")) {
      next();
      expect_symbol("{", t);
      const long long n = count(t);
      for (long long i = 0; i < n; ++i) {
        skip_comma();
        if (t.is("uv_vectors")) {
          mesh->uvs.push_back(uv_vector());
          continue;
        }
        const Vec3 v = parse_vector();
        if (t.is("vertex_vectors")) {
          mesh->vertices.push_back(v);
        } else {
          mesh->normals.push_back(length(v) > 0 ? normalize(v) : v);
        }
      }
      skip_comma();  // after the last one too: shapes.inc's HF macros write one
      expect_symbol("}", t);
    } else if (t.is("texture_list")) {
      next();
      expect_symbol("{", t);
      const long long n = count(t);
      for (long long i = 0; i < n; ++i) {
        skip_comma();
        const Token k = next();
        if (!k.is("texture"))
          fail(k, "expected 'texture' in 'texture_list', found " + k.describe());
        Texture tex = default_texture_;
        parse_texture(tex, k);
        mesh->textures.push_back(tex);
      }
      expect_symbol("}", t);
    } else if (t.is("face_indices") || t.is("normal_indices") || t.is("uv_indices")) {
      next();
      expect_symbol("{", t);
      const long long n = count(t);
      if (t.is("face_indices") && (triangles_ += n) > limits.mesh_triangles) {
        fail(t, fmt::format("the scene has more than {} mesh triangles", limits.mesh_triangles));
      }
      for (long long i = 0; i < n; ++i) {
        std::array<int, 3> f{};
        index_vector(t, f);
        if (t.is("face_indices")) {
          faces.push_back(f);
          // Optional texture indices: one, or three (one per corner).
          int tex[3] = {-1, -1, -1};
          int given = 0;
          for (; given < 3; ++given) {
            if (peek().is(",")) next();  // commas are optional, also before the next face
            // As in POV-Ray, an index starts with a float: a vector (the next face, maybe
            // a declared one: shapes.inc writes `F1 + A, F2 + A`) does not.
            const Value* named = peek().kind == TokenKind::Word ? find(peek().text) : nullptr;
            const bool vector =
                named && named->kind == Value::Kind::Numeric && !named->numeric.is_float();
            if (!starts_expression(peek()) || peek().is("<") || vector) break;
            const Token at = peek();
            const double x = parse_float();
            if (!(x >= 0 && x < 1e9) || x != std::floor(x))
              fail(at, "a texture index must be a non-negative whole number");
            tex[given] = static_cast<int>(x);
          }
          if (given == 3 && (tex[1] != tex[0] || tex[2] != tex[0])) {
            fail(t, "a face with a different texture at each corner (texture interpolation)" +
                        std::string(outside_subset()));
          }
          face_textures.push_back(tex[0]);
        } else if (t.is("normal_indices")) {
          normal_faces.push_back(f);
        } else {
          uv_faces.push_back(f);
        }
      }
      if (t.is("uv_indices")) uv_indices = t;
      expect_symbol("}", t);
    } else if (t.is("inside_vector")) {
      next();
      parse_vector();
    } else {
      break;
    }
  }
  if (faces.empty()) fail(keyword, "a mesh2 needs face_indices");
  if (!normal_faces.empty() && normal_faces.size() != faces.size()) {
    fail(keyword, fmt::format("'normal_indices' must have one entry per face ({})", faces.size()));
  }
  if (uv_indices && uv_faces.size() != faces.size()) {
    fail(*uv_indices, fmt::format("'uv_indices' must have one entry per face ({}), not {}",
                                  faces.size(), uv_faces.size()));
  }
  // Without uv_indices the uv vectors are indexed as the vertices are (POV-Ray's default).
  if (!uv_indices && !mesh->uvs.empty()) uv_faces = faces;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    MeshData::Triangle tri;
    for (int k = 0; k < 3; ++k) {
      if (faces[i][k] >= static_cast<int>(mesh->vertices.size())) {
        fail(keyword,
             fmt::format("face {} uses vertex {} of {}", i, faces[i][k], mesh->vertices.size()));
      }
      tri.v[k] = faces[i][k];
      if (!normal_faces.empty()) {
        if (normal_faces[i][k] >= static_cast<int>(mesh->normals.size())) {
          fail(keyword, fmt::format("face {} uses normal {} of {}", i, normal_faces[i][k],
                                    mesh->normals.size()));
        }
        tri.n[k] = normal_faces[i][k];
      }
    }
    for (int k = 0; uv_faces.size() > i && k < 3; ++k) {
      if (uv_faces[i][k] >= static_cast<int>(mesh->uvs.size())) {
        fail(uv_indices ? *uv_indices : keyword,
             fmt::format("face {} uses uv vector {} of {}", i, uv_faces[i][k], mesh->uvs.size()));
      }
      tri.uv[k] = uv_faces[i][k];
    }
    tri.texture = face_textures[i];
    if (tri.texture >= static_cast<int>(mesh->textures.size())) {
      fail(keyword,
           fmt::format("face {} uses texture {} of {}", i, tri.texture, mesh->textures.size()));
    }
    if (degenerate(mesh->vertices[tri.v[0]], mesh->vertices[tri.v[1]], mesh->vertices[tri.v[2]]))
      continue;
    mesh->triangles.push_back(tri);
  }
  if (mesh->triangles.empty()) fail(keyword, "a mesh2 needs at least one triangle with an area");
  o.mesh = std::move(mesh);
  parse_object_modifiers(o, keyword);
}

}  // namespace dispatcher::builtin
