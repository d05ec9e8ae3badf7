// isosurface { function { ... } [contained_by { box { a, b } | sphere { c, r } }]
//              [threshold T] [accuracy A] [max_gradient G] [open] [max_trace N |
//              all_intersections] modifiers }: its items may come in any order among the
// object's modifiers (parse_object_modifiers hands them here).
#include "adapters/builtin/sdl/keywords.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/builtin/sdl/parser_internal.h"
#include "adapters/engine.h"

#include <fmt/format.h>

#include <cmath>

namespace dispatcher::builtin {

using namespace parser_internal;

bool Parser::parse_isosurface_item(ObjectNode& o, const Token& t) {
  if (!(t.is("function") || t.is("contained_by") || t.is("threshold") || t.is("accuracy") ||
        t.is("max_gradient") || t.is("open") || t.is("max_trace") || t.is("all_intersections") ||
        t.is("evaluate") || t.is("method"))) {
    return false;
  }
  auto iso = std::make_shared<IsosurfaceShape>(*o.isosurface);
  auto positive = [&](const char* what) {
    const Token at = peek();
    const double v = parse_float();
    if (!(v > 0)) fail(at, fmt::format("an isosurface's '{}' must be positive", what));
    return v;
  };
  if (t.is("function")) {
    const std::shared_ptr<const Function> f = parse_function_block(t);
    if (f->params != 3)
      fail(t,
           fmt::format("an isosurface's function takes x, y and z, not {} parameters", f->params));
    iso->function = f;
  } else if (t.is("contained_by")) {
    expect_symbol("{", t);
    const Token k = next();
    if (!k.is("box") && !k.is("sphere")) {
      if (is_object_keyword(k))
        fail(k, "an isosurface contained by '" + k.text +
                    "' (POV-Ray's containers are a box or a sphere)");
      unexpected(k, "in 'contained_by'");
    }
    ObjectNode c = parse_object(k);
    --primitives_;  // a container is no object of the scene
    if (!c.transform.is_identity())
      fail(k, "a transformed container" + std::string(outside_subset()) +
                  " (transform the isosurface instead)");
    if (c.texture || c.interior)
      fail(k, "a texture or interior on an isosurface's container (it has none of its own)");
    expect_symbol("}", t);
    if (k.is("box")) {
      iso->sphere = false;
      iso->lo = vmin(c.a, c.b);
      iso->hi = vmax(c.a, c.b);
    } else {
      iso->sphere = true;
      iso->centre = c.a;
      iso->radius = c.radius;
    }
  } else if (t.is("threshold")) {
    iso->threshold = parse_float();
  } else if (t.is("accuracy")) {
    iso->accuracy = positive("accuracy");
  } else if (t.is("max_gradient")) {
    iso->max_gradient = positive("max_gradient");
  } else if (t.is("open")) {
    iso->open = true;
  } else if (t.is("max_trace")) {
    const Token at = peek();
    const double n = parse_float();
    if (!(n >= 1)) fail(at, "an isosurface's 'max_trace' must be at least 1");
    iso->max_trace = clamp_to_int(n, 1, 1 << 20);
  } else if (t.is("all_intersections")) {
    iso->max_trace = 1 << 20;
  } else {
    // evaluate P0, P1, P2 (POV-Ray adapts max_gradient as it renders) and the old method.
    fail(t, "an isosurface's '" + t.text + "'" + outside_subset() + " (give max_gradient instead)");
  }
  o.isosurface = std::move(iso);
  return true;
}

}  // namespace dispatcher::builtin
