// POV-Ray's `text`: a string of TrueType glyphs, read with FreeType, laid out as POV-Ray lays
// them out (em units; the first glyph's left edge at x = 0, each next one after the previous
// advance and the font's horizontal kerning, plus the text's offset vector).
#pragma once

#include "adapters/builtin/geometry/glyph.h"
#include "adapters/builtin/geometry/vecmath.h"

#include <memory>
#include <string>
#include <vector>

namespace dispatcher::builtin {

struct PlacedGlyph {
  std::shared_ptr<const GlyphOutline> outline;  // empty for a space
  Vec3 position;
};

// The glyphs of `text` (bytes, one character each, as POV-Ray reads an ASCII string) from the
// font file's contents. Throws std::runtime_error saying what is wrong with the font.
std::vector<PlacedGlyph> lay_out_text(const std::string& font_bytes, const std::string& text,
                                      Vec3 offset);

}  // namespace dispatcher::builtin
