// Text on report images (the node map's legend, compare's plot and contact sheet), drawn by
// OpenImageIO from a TrueType font given by its path, so that no other font stands in for it.
#pragma once

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <filesystem>
#include <string>

namespace dispatcher {

// DejaVu Sans, from Debian's fonts-dejavu-core (scripts/setup installs it).
inline const std::filesystem::path kLabelFont = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

using TextAlignX = OIIO::ImageBufAlgo::TextAlignX;
using TextAlignY = OIIO::ImageBufAlgo::TextAlignY;

// Draws `text` `size` pixels high in `colour` (3 channels) over `image`, placed at (x, y) by
// the alignments (by default its top-left corner). Throws Error naming the font when it is
// missing or cannot be drawn with.
void draw_label(OIIO::ImageBuf& image, int x, int y, const std::string& text, int size,
                const float colour[3], const std::filesystem::path& font,
                TextAlignX align_x = TextAlignX::Left, TextAlignY align_y = TextAlignY::Top);

// Width in pixels of `text` drawn `size` pixels high. Throws Error as draw_label does.
int label_width(const std::string& text, int size, const std::filesystem::path& font);

// The longest start of `text` (whole UTF-8 characters) at most `width` pixels wide.
std::string fit_label(const std::string& text, int width, int size,
                      const std::filesystem::path& font);

}  // namespace dispatcher
