#include "dispatcher/core/labels.h"

#include "dispatcher/core/errors.h"

#include <ft2build.h>
#include FT_FREETYPE_H
#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <mutex>
#include <system_error>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

void require_font(const fs::path& font) {
  std::error_code ec;
  if (!fs::is_regular_file(font, ec)) {
    throw Error(font.string() +
                ": the font for the labels of report images is missing (Debian's "
                "fonts-dejavu-core has it; scripts/setup installs it)");
  }
}

// The faces opened so far, one per font file, for the life of the process (FreeType's faces
// are not for two threads at once: every use holds the lock).
std::mutex faces_lock;

FT_Face face_for(const fs::path& font) {
  static FT_Library library = nullptr;
  static std::map<std::string, FT_Face> faces;
  if (!library) {
    if (const FT_Error e = FT_Init_FreeType(&library)) {
      library = nullptr;
      throw Error(
          fmt::format("cannot start FreeType for the labels of report images (error {})", int(e)));
    }
  }
  auto it = faces.find(font.string());
  if (it != faces.end()) return it->second;
  FT_Face face = nullptr;
  if (const FT_Error e = FT_New_Face(library, font.c_str(), 0, &face))
    throw Error(fmt::format("{}: cannot read the font for the labels (FreeType error {})",
                            font.string(), int(e)));
  return faces.emplace(font.string(), face).first->second;
}

// The next character of UTF-8 text at i (moved past it); a byte that starts no character
// reads as U+FFFD.
char32_t next_character(const std::string& s, size_t& i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char b = byte(i++);
  const int more = b < 0x80 ? 0 : (b >> 5) == 6 ? 1 : (b >> 4) == 14 ? 2 : (b >> 3) == 30 ? 3 : -1;
  if (more < 0) return 0xFFFD;
  char32_t c = more == 0 ? b : b & (0x3F >> more);
  for (int k = 0; k < more; ++k) {
    if (i >= s.size() || (byte(i) & 0xC0) != 0x80) return 0xFFFD;
    c = (c << 6) | (byte(i++) & 0x3F);
  }
  return c;
}

struct Glyph {
  int x, y, width, rows;  // the bitmap's top-left corner from the pen's start on the baseline
  std::vector<unsigned char> coverage;
};

// The text's glyphs and its ink box (x0, y0)-(x1, y1), y down from the baseline.
struct Layout {
  std::vector<Glyph> glyphs;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

Layout lay_out(const std::string& text, int size, const fs::path& font) {
  require_font(font);
  Layout out;
  std::lock_guard<std::mutex> lock(faces_lock);
  FT_Face face = face_for(font);
  if (const FT_Error e = FT_Set_Pixel_Sizes(face, 0, static_cast<FT_UInt>(std::max(1, size))))
    throw Error(fmt::format("{}: cannot draw labels {} pixels high (FreeType error {})",
                            font.string(), size, int(e)));
  int pen = 0;
  bool inked = false;
  FT_UInt previous = 0;
  for (size_t i = 0; i < text.size();) {
    const FT_UInt index = FT_Get_Char_Index(face, next_character(text, i));
    if (FT_HAS_KERNING(face) && previous && index) {
      FT_Vector k;
      if (!FT_Get_Kerning(face, previous, index, FT_KERNING_DEFAULT, &k)) pen += int(k.x >> 6);
    }
    previous = index;
    if (const FT_Error e = FT_Load_Glyph(face, index, FT_LOAD_RENDER))
      throw Error(fmt::format("{}: cannot draw the label '{}' (FreeType error {})", font.string(),
                              text, int(e)));
    const FT_GlyphSlot slot = face->glyph;
    const FT_Bitmap& b = slot->bitmap;
    Glyph g{pen + slot->bitmap_left, -slot->bitmap_top, int(b.width), int(b.rows), {}};
    if (g.width > 0 && g.rows > 0 && b.pixel_mode == FT_PIXEL_MODE_GRAY) {
      g.coverage.resize(size_t(g.width) * g.rows);
      for (int r = 0; r < g.rows; ++r)
        std::copy_n(b.buffer + std::ptrdiff_t(r) * b.pitch, g.width,
                    g.coverage.begin() + std::ptrdiff_t(r) * g.width);
      out.x0 = inked ? std::min(out.x0, g.x) : g.x;
      out.y0 = inked ? std::min(out.y0, g.y) : g.y;
      out.x1 = inked ? std::max(out.x1, g.x + g.width) : g.x + g.width;
      out.y1 = inked ? std::max(out.y1, g.y + g.rows) : g.y + g.rows;
      inked = true;
      out.glyphs.push_back(std::move(g));
    }
    pen += int(slot->advance.x >> 6);
  }
  if (!inked) out.x1 = pen;  // spaces only
  return out;
}

}  // namespace

void draw_label(std::vector<float>& rgb, int width, int x, int y, const std::string& text, int size,
                const float colour[3], const fs::path& font, TextAlignX align_x,
                TextAlignY align_y) {
  const Layout l = lay_out(text, size, font);
  const int height = width > 0 ? int(rgb.size() / (3 * size_t(width))) : 0;
  const int ox = x - (align_x == TextAlignX::Left    ? l.x0
                      : align_x == TextAlignX::Right ? l.x1
                                                     : (l.x0 + l.x1) / 2);
  const int oy = y - (align_y == TextAlignY::Top      ? l.y0
                      : align_y == TextAlignY::Bottom ? l.y1
                      : align_y == TextAlignY::Center ? (l.y0 + l.y1) / 2
                                                      : 0);
  for (const Glyph& g : l.glyphs)
    for (int r = 0; r < g.rows; ++r) {
      const int py = oy + g.y + r;
      if (py < 0 || py >= height) continue;
      for (int c = 0; c < g.width; ++c) {
        const int px = ox + g.x + c;
        if (px < 0 || px >= width) continue;
        const float a = g.coverage[size_t(r) * g.width + c] / 255.f;
        float* p = &rgb[(size_t(py) * width + px) * 3];
        for (int k = 0; k < 3; ++k) p[k] = p[k] * (1 - a) + colour[k] * a;
      }
    }
}

void fill_box(std::vector<float>& rgb, int width, int x0, int y0, int x1, int y1,
              const float c[3]) {
  const int height = width > 0 ? int(rgb.size() / (3 * size_t(width))) : 0;
  x0 = std::max(x0, 0), y0 = std::max(y0, 0);
  x1 = std::min(x1, width - 1), y1 = std::min(y1, height - 1);
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) std::copy_n(c, 3, &rgb[(size_t(y) * width + x) * 3]);
}

int label_width(const std::string& text, int size, const fs::path& font) {
  if (text.empty()) {
    require_font(font);
    return 0;
  }
  const Layout l = lay_out(text, size, font);
  return l.x1 - l.x0;
}

std::string fit_label(const std::string& text, int width, int size, const fs::path& font) {
  std::string fit = text;
  while (!fit.empty() && label_width(fit, size, font) > width) {
    // The last character goes: its continuation bytes, then its first byte.
    while (!fit.empty() && (static_cast<unsigned char>(fit.back()) & 0xC0) == 0x80) fit.pop_back();
    if (!fit.empty()) fit.pop_back();
  }
  return fit;
}

}  // namespace dispatcher
