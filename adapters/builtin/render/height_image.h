// The heights of a height_field image, read as POV-Ray 3.7 reads them (its image_height_at,
// without gamma): a palette image's index times 256; a grey image's value scaled to 0..65535;
// a colour image of 8 bits per channel red * 256 + green (red the high byte), of 16 bits its
// grey value (0.297 r + 0.589 g + 0.114 b) scaled to 0..65535. PNG files are read with
// libpng (which keeps a palette image's indices), GIF files (always palette images) and
// Fractint's POT files (a GIF twice as wide, the right half the low bytes of the left half's
// 16-bit values) by their own LZW decoder here.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace dispatcher::builtin {

struct HeightImage {
  int width = 0, height = 0;
  std::vector<double> heights;  // row by row from the image's top row, 0..65535
  bool palette = false;         // a palette image: the heights are its indices times 256
};

// False with the reason in `error` when the file cannot be read, or is a PNG of a kind
// POV-Ray's rules leave unclear (grey of fewer than 8 bits).
bool read_height_png(const std::filesystem::path& path, HeightImage& out, std::string& error);
// A GIF (pot false) or POT file (pot true); interlaced GIFs are refused, as POV-Ray refuses
// them.
bool read_height_gif(const std::filesystem::path& path, bool pot, HeightImage& out,
                     std::string& error);

}  // namespace dispatcher::builtin
