#include "adapters/builtin/sdl/font.h"

#include <ft2build.h>
#include FT_FREETYPE_H
#include FT_OUTLINE_H

#include <map>
#include <stdexcept>

namespace dispatcher::builtin {

namespace {

constexpr int kCurveSegments = 16;  // straight pieces per quadratic or cubic curve

struct Library {
  FT_Library lib = nullptr;
  FT_Face face = nullptr;
  ~Library() {
    if (face) FT_Done_Face(face);
    if (lib) FT_Done_FreeType(lib);
  }
};

// Outline decomposition into edges, in font units scaled by `scale`.
struct Flattener {
  GlyphOutline* out;
  double scale;
  double x = 0, y = 0;
  void line(double x1, double y1) {
    out->add(x * scale, y * scale, x1 * scale, y1 * scale);
    x = x1;
    y = y1;
  }
};

int move_to(const FT_Vector* to, void* user) {
  auto* f = static_cast<Flattener*>(user);
  f->x = double(to->x);
  f->y = double(to->y);
  return 0;
}
int line_to(const FT_Vector* to, void* user) {
  static_cast<Flattener*>(user)->line(double(to->x), double(to->y));
  return 0;
}
int conic_to(const FT_Vector* c, const FT_Vector* to, void* user) {
  auto* f = static_cast<Flattener*>(user);
  const double x0 = f->x, y0 = f->y;
  for (int i = 1; i <= kCurveSegments; ++i) {
    const double s = double(i) / kCurveSegments, u = 1 - s;
    f->line(u * u * x0 + 2 * u * s * double(c->x) + s * s * double(to->x),
            u * u * y0 + 2 * u * s * double(c->y) + s * s * double(to->y));
  }
  return 0;
}
int cubic_to(const FT_Vector* c1, const FT_Vector* c2, const FT_Vector* to, void* user) {
  auto* f = static_cast<Flattener*>(user);
  const double x0 = f->x, y0 = f->y;
  for (int i = 1; i <= kCurveSegments; ++i) {
    const double s = double(i) / kCurveSegments, u = 1 - s;
    const double a = u * u * u, b = 3 * u * u * s, c = 3 * u * s * s, d = s * s * s;
    f->line(a * x0 + b * double(c1->x) + c * double(c2->x) + d * double(to->x),
            a * y0 + b * double(c1->y) + c * double(c2->y) + d * double(to->y));
  }
  return 0;
}

}  // namespace

std::vector<PlacedGlyph> lay_out_text(const std::string& font_bytes, const std::string& text,
                                      Vec3 offset) {
  Library ft;
  if (FT_Init_FreeType(&ft.lib)) throw std::runtime_error("FreeType could not start");
  if (FT_New_Memory_Face(ft.lib, reinterpret_cast<const FT_Byte*>(font_bytes.data()),
                         static_cast<FT_Long>(font_bytes.size()), 0, &ft.face))
    throw std::runtime_error("not a font FreeType can read");
  if (!FT_IS_SCALABLE(ft.face) || ft.face->units_per_EM == 0)
    throw std::runtime_error("not an outline (TrueType) font");
  const double unit = 1.0 / ft.face->units_per_EM;
  const FT_Outline_Funcs funcs{move_to, line_to, conic_to, cubic_to, 0, 0};
  std::map<FT_UInt, std::shared_ptr<const GlyphOutline>> cache;
  std::vector<PlacedGlyph> out;
  Vec3 total(0, 0, 0);
  FT_UInt previous = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto code = static_cast<unsigned char>(text[i]);
    const FT_UInt index = FT_Get_Char_Index(ft.face, code);  // 0: the font's missing glyph
    if (FT_Load_Glyph(ft.face, index, FT_LOAD_NO_SCALE | FT_LOAD_NO_HINTING | FT_LOAD_NO_BITMAP))
      throw std::runtime_error("cannot read the glyph of character " + std::to_string(code));
    const FT_GlyphSlot slot = ft.face->glyph;
    if (slot->format != FT_GLYPH_FORMAT_OUTLINE)
      throw std::runtime_error("the glyph of character " + std::to_string(code) +
                               " is not an outline");
    std::shared_ptr<const GlyphOutline>& outline = cache[index];
    if (!outline) {
      auto g = std::make_shared<GlyphOutline>();
      Flattener f{g.get(), unit};
      if (FT_Outline_Decompose(&slot->outline, &funcs, &f))
        throw std::runtime_error("cannot read the outline of character " + std::to_string(code));
      outline = std::move(g);
    }
    FT_BBox box;
    FT_Outline_Get_CBox(&slot->outline, &box);
    const double x_min = double(box.xMin), lsb = double(slot->metrics.horiBearingX);
    const double advance = double(slot->metrics.horiAdvance);
    Vec3 at = total;
    if (i == 0) {
      // The first glyph's left edge at the origin.
      at.x = -x_min * unit;
      total.x = (advance - lsb) * unit;
    } else {
      FT_Vector kern{0, 0};
      if (FT_HAS_KERNING(ft.face))
        FT_Get_Kerning(ft.face, previous, index, FT_KERNING_UNSCALED, &kern);
      const double k = std::max(double(kern.x), -double(ft.face->units_per_EM));
      at.x = total.x + (lsb - x_min + k) * unit;
      total.x += (advance + k) * unit;
    }
    out.push_back({outline, at});
    total = total + offset;
    previous = index;
  }
  return out;
}

}  // namespace dispatcher::builtin
