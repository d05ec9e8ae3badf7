#include "dispatcher/core/labels.h"

#include "adapters/engine.h"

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

}  // namespace

void draw_label(OIIO::ImageBuf& image, int x, int y, const std::string& text, int size,
                const float colour[3], const fs::path& font, TextAlignX align_x,
                TextAlignY align_y) {
  require_font(font);
  if (text.empty()) return;
  if (!OIIO::ImageBufAlgo::render_text(image, x, y, text, size, font.string(),
                                       OIIO::cspan<float>(colour, 3), align_x, align_y)) {
    throw Error(font.string() + ": cannot draw the label '" + text + "': " + image.geterror());
  }
}

int label_width(const std::string& text, int size, const fs::path& font) {
  require_font(font);
  if (text.empty()) return 0;
  const OIIO::ROI box = OIIO::ImageBufAlgo::text_size(text, size, font.string());
  if (!box.defined()) {
    throw Error(font.string() + ": cannot measure the label '" + text + "': " + OIIO::geterror());
  }
  return box.width();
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
