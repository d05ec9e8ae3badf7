#include "dispatcher/compare/pixel_font.h"

#include <cctype>

namespace dispatcher {

namespace {

// Rows of three pixels, top to bottom.
const char* glyph(char c) {
  switch (std::toupper(static_cast<unsigned char>(c))) {
    case '0': return "111101101101111";
    case '1': return "010110010010111";
    case '2': return "111001111100111";
    case '3': return "111001111001111";
    case '4': return "101101111001001";
    case '5': return "111100111001111";
    case '6': return "111100111101111";
    case '7': return "111001001001001";
    case '8': return "111101111101111";
    case '9': return "111101111001111";
    case 'A': return "010101111101101";
    case 'B': return "110101110101110";
    case 'C': return "011100100100011";
    case 'D': return "110101101101110";
    case 'E': return "111100110100111";
    case 'F': return "111100110100100";
    case 'G': return "011100101101011";
    case 'H': return "101101111101101";
    case 'I': return "111010010010111";
    case 'J': return "001001001101010";
    case 'K': return "101101110101101";
    case 'L': return "100100100100111";
    case 'M': return "101111111101101";
    case 'N': return "110101101101101";
    case 'O': return "010101101101010";
    case 'P': return "110101110100100";
    case 'Q': return "010101101110011";
    case 'R': return "110101110101101";
    case 'S': return "011100010001110";
    case 'T': return "111010010010010";
    case 'U': return "101101101101111";
    case 'V': return "101101101101010";
    case 'W': return "101101111111101";
    case 'X': return "101101010101101";
    case 'Y': return "101101010010010";
    case 'Z': return "111001010100111";
    case '.': return "000000000000010";
    case ',': return "000000000010100";
    case ':': return "000010000010000";
    case '=': return "000111000111000";
    case '-': return "000000111000000";
    case '+': return "000010111010000";
    case '/': return "001001010100100";
    case '_': return "000000000000111";
    case '(': return "010100100100010";
    case ')': return "010001001001010";
    case '%': return "101001010100101";
    default: return "000000000000000";
  }
}

}  // namespace

void draw_text(std::vector<float>& img, int w, int h, int x, int y, const std::string& s,
               int scale, const float colour[3]) {
  for (char c : s) {
    const char* g = glyph(c);
    for (int gy = 0; gy < 5; ++gy)
      for (int gx = 0; gx < 3; ++gx)
        if (g[gy * 3 + gx] == '1')
          for (int sy = 0; sy < scale; ++sy)
            for (int sx = 0; sx < scale; ++sx) {
              int px = x + gx * scale + sx, py = y + gy * scale + sy;
              if (px >= 0 && py >= 0 && px < w && py < h)
                for (int k = 0; k < 3; ++k) img[(size_t(py) * w + px) * 3 + k] = colour[k];
            }
    x += 4 * scale;
  }
}

int text_width(const std::string& text, int scale) { return int(text.size()) * 4 * scale; }

}  // namespace dispatcher
