// Object syntax of the blob, the height field and the polygon (the other shapes are in
// object_syntax.cpp).
#include "adapters/builtin/render/height_image.h"
#include "adapters/builtin/render/image_map.h"
#include "adapters/builtin/sdl/keywords.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/builtin/sdl/parser_internal.h"
#include "adapters/engine.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>

namespace dispatcher::builtin {

using namespace parser_internal;

// blob { [threshold T] components... [sturm] [hierarchy [B]] modifiers }, the components
//   sphere { <c>, r, [strength] S  component-modifiers }
//   cylinder { <a>, <b>, r, [strength] S  component-modifiers }
//   component S, r, <c>   (the old syntax)
// where a component's modifiers are its transforms (its textures are refused: POV-Ray mixes
// them by the components' fields).
void Parser::parse_blob(ObjectNode& o, const Token& keyword) {
  o.kind = ObjectNode::Kind::Blob;
  auto blob = std::make_shared<BlobShape>();
  std::optional<Token> threshold_at;
  auto radius = [&](const char* what) {
    const Token at = peek();
    const double v = parse_float();
    if (!(v > 0)) fail(at, fmt::format("a blob {}'s radius must be positive", what));
    return v;
  };
  for (;;) {
    const Token t = peek();
    if (t.is("threshold")) {
      next();
      threshold_at = peek();
      blob->threshold = parse_float();
    } else if (t.is("component")) {
      next();
      const double strength = parse_float();
      skip_comma();
      const double r = radius("component");
      skip_comma();
      const Vec3 c = parse_vector();
      blob->add_sphere(c, r, strength, Transform{});
    } else if (t.is("sphere") || t.is("cylinder")) {
      next();
      expect_symbol("{", t);
      const bool sphere = t.is("sphere");
      const Token at = peek();
      const Vec3 a = parse_vector();
      skip_comma();
      const Vec3 b = sphere ? a : parse_vector();
      if (!sphere) skip_comma();
      const double r = radius(sphere ? "sphere" : "cylinder");
      skip_comma();
      if (peek().is("strength")) next();
      const double strength = parse_float();
      if (!sphere && length(b - a) < 1e-10)
        fail(at, "a blob cylinder's two end points must differ");
      Transform placement;
      for (;;) {
        const Token m = next();
        if (m.kind == TokenKind::End) unterminated(t);
        if (m.is("}")) break;
        Transform tr;
        if (parse_transform_item(m, tr)) {
          placement = tr * placement;
        } else if (m.is("texture") || m.is("pigment") || m.is("normal") || m.is("finish")) {
          fail(m, "a '" + m.text + "' on a blob component (POV-Ray mixes the components' " +
                      "textures by their fields)" + outside_subset());
        } else {
          unexpected(m, "in a blob's " + t.describe());
        }
      }
      if (sphere) {
        blob->add_sphere(a, r, strength, placement);
      } else {
        blob->add_cylinder(a, b, r, strength, placement);
      }
    } else {
      break;
    }
  }
  if (blob->elements.empty()) fail(keyword, "a blob needs at least one component");
  if (!(blob->threshold > 0)) {
    fail(threshold_at ? *threshold_at : keyword,
         "a blob 'threshold' that is not positive (the field is then above it everywhere "
         "outside the components)" +
             std::string(outside_subset()));
  }
  o.blob = std::move(blob);
}

// height_field { [png | gif | pot] "file" [smooth] [water_level W] modifiers }: the image's
// heights on the unit square (x and z from 0 to 1, y from 0 to 1; the image's bottom row at
// z = 0). Without a type the file's extension decides (.png, .gif). Other image types and
// `function` are refused.
void Parser::parse_height_field(ObjectNode& o, const Token& /*keyword*/) {
  o.kind = ObjectNode::Kind::HeightField;
  const Token t = peek();
  static const char* const refused[] = {"tga", "pgm", "ppm", "jpeg", "tiff",
                                        "sys", "iff", "bmp", "exr",  "hdr"};
  if (t.is("function"))
    fail(t, "'height_field { function ... }' (functions)" + std::string(outside_subset()));
  for (const char* type : refused) {
    if (t.is(type))
      fail(t, "a height_field from a '" + t.text + "' file" + outside_subset() +
                  " (it reads PNG, GIF and POT files)");
  }
  std::string type;
  if (t.is("png") || t.is("gif") || t.is("pot")) type = next().text;
  const Token at = peek();
  const std::string name = parse_string_expression();
  if (type.empty()) {
    std::string ext = std::filesystem::path(name).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext != ".png" && ext != ".gif") {
      fail(at, fmt::format("a height_field from \"{}\" (not a .png or .gif file){} (it reads "
                           "PNG, GIF and POT files)",
                           name, outside_subset()));
    }
    type = ext.substr(1);
  }
  if (peek().is("gamma") || peek().is("premultiplied")) {
    const Token g = next();
    fail(g, "'" + g.text + "' in a height_field's image" + std::string(outside_subset()));
  }
  if (files)
    fail(at, fmt::format("height field \"{}\": not read from an in-memory file set", name));
  const std::filesystem::path found = find_image_file(name, search_dirs());
  if (found.empty()) fail(at, fmt::format("cannot find the height_field image \"{}\"", name));
  HeightImage image;
  std::string error;
  const bool read = type == "png" ? read_height_png(found, image, error)
                                  : read_height_gif(found, type == "pot", image, error);
  if (!read) {
    if (error.find("height_field from") != std::string::npos) fail(at, error + outside_subset());
    fail(at, error);
  }
  if (image.width < 2 || image.height < 2) {
    fail(at, fmt::format("a height_field image needs at least 2x2 pixels, not {}x{}", image.width,
                         image.height));
  }
  files_read_.push_back(found);
  bool smooth = false;
  double water = 0;
  for (;;) {
    if (peek().is("smooth")) {
      next();
      smooth = true;
    } else if (peek().is("water_level")) {
      next();
      water = parse_float();
    } else {
      break;
    }
  }
  // Row z of the grid is the image's row from the bottom.
  std::vector<double> heights(image.heights.size());
  const auto w = static_cast<std::size_t>(image.width);
  for (std::size_t z = 0; z < static_cast<std::size_t>(image.height); ++z) {
    const std::size_t row = static_cast<std::size_t>(image.height) - 1 - z;
    std::copy_n(image.heights.begin() + static_cast<std::ptrdiff_t>(row * w), w,
                heights.begin() + static_cast<std::ptrdiff_t>(z * w));
  }
  o.height_field = std::make_shared<const HeightFieldShape>(
      HeightFieldShape::build(image.width, image.height, std::move(heights), water, smooth));
  o.transform = Transform::scale({1.0 / (image.width - 1), 1.0 / 65536, 1.0 / (image.height - 1)});
}

// polygon { n, <p>... modifiers }: the points (2D ones in the x-y plane) in one plane, each
// outline closed by repeating its first point (an open last one is closed, as POV-Ray does).
// Collinear points or points off one plane give no surface (POV-Ray ignores the polygon).
void Parser::parse_polygon(ObjectNode& o, const Token& keyword) {
  o.kind = ObjectNode::Kind::Polygon;
  const Token count = peek();
  const double n = parse_float();
  if (!(n >= 3 && n <= static_cast<double>(limits.mesh_triangles)))
    fail(count, "a polygon needs at least three points");
  std::vector<Vec3> points;
  for (int i = 0; i < static_cast<int>(n); ++i) {
    skip_comma();
    if (peek().is("}")) fail(peek(), fmt::format("a polygon of {} points ends after {}", n, i));
    points.push_back(parse_vector());
  }
  // POV-Ray's closing rule: a point equal to the current outline's first closes it, and
  // the next point starts another.
  bool closed = false;
  Vec3 first = points[0];
  for (std::size_t i = 1; i < points.size(); ++i) {
    closed = false;
    const Vec3 d = points[i] - first;
    if (std::abs(d.x) < 1e-10 && std::abs(d.y) < 1e-10 && std::abs(d.z) < 1e-10) {
      points[i] = first;
      if (++i < points.size()) first = points[i];
      closed = true;
    }
  }
  if (!closed) points.push_back(first);
  auto shape = std::make_shared<PolygonShape>();
  Transform frame;
  if (PolygonShape::from_points(points, *shape, frame)) {
    o.polygon = std::move(shape);
    o.transform = frame;
  }
  (void)keyword;
}

}  // namespace dispatcher::builtin
