// Text and boxes on report images (the node map's legend, the charts, compare's plot and
// contact sheet): RGB floats, row-major from the top. Text is drawn with FreeType from a
// TrueType font given by its path, so that no other font stands in for it.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace dispatcher {

// DejaVu Sans, from Debian's fonts-dejavu-core (scripts/setup installs it).
inline const std::filesystem::path kLabelFont = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

// Where (x, y) lies on the text's ink: its left edge, centre or right edge; its top, centre,
// bottom or baseline.
enum class TextAlignX { Left, Right, Center };
enum class TextAlignY { Baseline, Top, Bottom, Center };

// Draws `text` `size` pixels high in `colour` over `rgb` (3 floats per pixel, row-major from
// the top, `width` pixels a row), placed at (x, y) by the alignments (by default its top-left
// corner); what falls outside the image is cut off. Throws Error naming the font when it is
// missing or cannot be drawn with.
void draw_label(std::vector<float>& rgb, int width, int x, int y, const std::string& text, int size,
                const float colour[3], const std::filesystem::path& font,
                TextAlignX align_x = TextAlignX::Left, TextAlignY align_y = TextAlignY::Top);

// Fills the box with corners (x0, y0) and (x1, y1), both inside it, in colour `c`; what falls
// outside the image is cut off.
void fill_box(std::vector<float>& rgb, int width, int x0, int y0, int x1, int y1, const float c[3]);

// Width in pixels of `text` drawn `size` pixels high. Throws Error as draw_label does.
int label_width(const std::string& text, int size, const std::filesystem::path& font);

// The longest start of `text` (whole UTF-8 characters) at most `width` pixels wide.
std::string fit_label(const std::string& text, int width, int size,
                      const std::filesystem::path& font);

}  // namespace dispatcher
