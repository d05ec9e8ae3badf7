// Display-referred images the way Blender writes them: the linear (premultiplied) frame through
// an OpenColorIO view transform (OpenImageIO's OCIO support and Blender's own config), with the
// scene's exposure, look and gamma, quantised as Blender quantises. Measured against Blender
// 3.4's PNG and TIFF output (8 and 16 bit, opaque and transparent film): identical values.
#pragma once

#include "adapters/engine.h"

#include <cstdint>
#include <string>
#include <vector>

namespace dispatcher {

// The process space of `look` in an OCIO config file: Blender applies a look there and runs
// the view from it. Empty when the config has no such look. Throws Error when the file
// cannot be read.
std::string look_process_space(const std::string& config, const std::string& look);

// Checks that the transform can be applied (config, display, view, look); throws Error saying
// which part is missing, with what the config offers.
void check_display_transform(const DisplayTransform& t);

// Display values of linear RGB or RGBA pixels (premultiplied alpha), row-major: the colour is
// un-premultiplied, scaled by 2^exposure, put through the look, the view and 1/gamma; alpha
// is kept. Throws Error.
std::vector<float> display_values(const DisplayTransform& t, int width, int height, int channels,
                                  const std::vector<float>& linear);

// Blender's rounding of a display value to an integer of `bits` (8 or 16), clamped.
std::uint16_t quantise(float value, int bits);

// An image ready for the file: integers of `bits`, and whether the colour is premultiplied
// by alpha. Blender writes straight colour to PNG and to 8-bit TIFF, but premultiplied colour
// (marked as associated alpha) to 16-bit TIFF.
struct EncodedImage {
  std::vector<std::uint16_t> values;
  bool associated_alpha = false;
};
EncodedImage encode_display(const DisplayTransform& t, int width, int height, int channels,
                            const std::vector<float>& linear, int bits, bool tiff);

}  // namespace dispatcher
