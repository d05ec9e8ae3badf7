// Pixels of an image_map (dispatcher/core/image_read.h). The values are kept as the file has them
// (0..1); how they become colours depends on the scene's gamma handling (patterns.cpp).
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace dispatcher::builtin {

struct ImageMap {
  std::string path;
  int width = 0, height = 0;
  bool has_alpha = false;
  std::vector<float> rgba;      // row-major from the top row, 4 floats per pixel, as stored
  std::optional<double> gamma;  // the scene's `gamma` for it; unset: the file's (sRGB)
  bool linear_file = false;     // float formats (EXR, HDR) hold linear values
};

// Looks `name` up (absolute, or in `directories` in order) and reads it. On failure returns
// null and says why in `error`. Images are cached by path for the life of the process, so
// every frame and parse shares one copy.
// `name` as given when absolute, else the first of `directories` that holds it; empty if none.
std::filesystem::path find_image_file(const std::string& name,
                                      const std::vector<std::filesystem::path>& directories);

std::shared_ptr<const ImageMap> load_image_map(
    const std::string& name, const std::vector<std::filesystem::path>& directories,
    std::optional<double> gamma, std::string& error);

}  // namespace dispatcher::builtin
