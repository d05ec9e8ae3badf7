// Reads the tile Blender wrote (32-bit float EXR, cropped to the bucket) as RGBA floats.
#pragma once

#include <filesystem>
#include <vector>

namespace dispatcher::blender {

// Row-major RGBA, top row first, exactly as stored (no conversion, so the merged frame can be
// bit-identical to Blender's own file). A file without alpha reads as alpha 1. Throws Error
// when the file is missing, unreadable or not width x height.
std::vector<float> read_rgba_tile(const std::filesystem::path& file, int width, int height);

}  // namespace dispatcher::blender
