// A 3x5 pixel font for labels in report images (maps, plots, contact sheets): digits, capital
// letters (lower case is drawn as upper case) and a little punctuation.
#pragma once

#include <string>
#include <vector>

namespace dispatcher {

// Draws `text` into an RGB image (w x h, 3 floats per pixel) with its top-left corner at (x, y),
// each font pixel `scale` x `scale` image pixels, clipped at the edges.
void draw_text(std::vector<float>& rgb, int w, int h, int x, int y, const std::string& text,
               int scale, const float colour[3]);

// Width in image pixels of `text` at `scale`.
int text_width(const std::string& text, int scale);

}  // namespace dispatcher
