#include "adapters/builtin/render/image_map.h"

#include "dispatcher/core/errors.h"
#include "dispatcher/core/image_read.h"

#include <map>
#include <mutex>

namespace dispatcher::builtin {

namespace {
std::mutex cache_mutex;
std::map<std::string, std::shared_ptr<const ImageMap>> cache;  // by path, without gamma

std::shared_ptr<ImageMap> read(const std::filesystem::path& p, std::string& error) {
  DecodedImage file;
  try {
    file = read_image(p);
  } catch (const Error& e) {
    error = e.what();
    return nullptr;
  }
  auto img = std::make_shared<ImageMap>();
  img->path = p.string();
  img->width = file.width;
  img->height = file.height;
  const int n = file.channels;
  img->has_alpha = n == 2 || n >= 4;
  img->linear_file = file.float_file;
  img->rgba.resize(static_cast<std::size_t>(file.width) * file.height * 4);
  const std::vector<float>& pixels = file.pixels;
  for (std::size_t i = 0; i < static_cast<std::size_t>(file.width) * file.height; ++i) {
    const float* s = &pixels[i * n];
    float* d = &img->rgba[i * 4];
    if (n <= 2) {
      d[0] = d[1] = d[2] = s[0];
      d[3] = n == 2 ? s[1] : 1.0f;
    } else {
      d[0] = s[0];
      d[1] = s[1];
      d[2] = s[2];
      d[3] = n >= 4 ? s[3] : 1.0f;
    }
  }
  return img;
}
}  // namespace

std::filesystem::path find_image_file(const std::string& name,
                                      const std::vector<std::filesystem::path>& directories) {
  const std::filesystem::path p(name);
  std::error_code ec;
  if (p.is_absolute()) return std::filesystem::is_regular_file(p, ec) ? p : std::filesystem::path();
  for (const auto& d : directories) {
    if (std::filesystem::is_regular_file(d / p, ec)) return d / p;
  }
  return {};
}

std::shared_ptr<const ImageMap> load_image_map(
    const std::string& name, const std::vector<std::filesystem::path>& directories,
    std::optional<double> gamma, std::string& error) {
  const std::filesystem::path found = find_image_file(name, directories);
  std::error_code ec;
  if (found.empty()) {
    error = "cannot find image file \"" + name + "\"";
    return nullptr;
  }
  // Keyed by path and modification time: a file rewritten between two parses is read anew.
  const auto stamp = std::filesystem::last_write_time(found, ec).time_since_epoch().count();
  const std::string key = std::filesystem::absolute(found, ec).lexically_normal().string() + "@" +
                          std::to_string(stamp);
  std::shared_ptr<const ImageMap> base;
  {
    std::lock_guard<std::mutex> lock(cache_mutex);
    auto it = cache.find(key);
    if (it != cache.end()) base = it->second;
  }
  if (!base) {
    std::shared_ptr<ImageMap> img = read(found, error);
    if (!img) return nullptr;
    std::lock_guard<std::mutex> lock(cache_mutex);
    base = cache.emplace(key, std::move(img)).first->second;
  }
  if (!gamma) return base;
  auto copy = std::make_shared<ImageMap>(*base);
  copy->gamma = gamma;
  return copy;
}

}  // namespace dispatcher::builtin
