#include "dispatcher/run/display.h"

#include <OpenImageIO/color.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <fmt/format.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <regex>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

std::string trim(std::string s) {
  auto b = s.find_first_not_of(" \t\r\"'");
  auto e = s.find_last_not_of(" \t\r\"'");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (auto& n : names) s += (s.empty() ? "'" : ", '") + n + "'";
  return s.empty() ? "none" : s;
}

// One parsed config per file: a config is read once per job, not once per frame.
OIIO::ColorConfig& config_of(const std::string& path) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<OIIO::ColorConfig>> configs;
  std::lock_guard<std::mutex> lock(mutex);
  auto& c = configs[path];
  if (!c) {
    if (!fs::is_regular_file(path))
      throw Error("colour management: the OpenColorIO config '" + path + "' does not exist");
    c = std::make_unique<OIIO::ColorConfig>(path);
    if (c->error()) {
      std::string why = c->geterror();
      c.reset();
      throw Error("colour management: cannot read the OpenColorIO config '" + path + "': " + why);
    }
  }
  return *c;
}

// The look Blender applies with this view: none for "None", for a view-specific look
// ("View - Look") of another view, or for a look without a process space.
std::string applied_look(const DisplayTransform& t, std::string* space) {
  if (t.look.empty() || t.look == "None") return {};
  auto dash = t.look.find(" - ");
  if (dash != std::string::npos && t.look.substr(0, dash) != t.view) return {};
  *space = look_process_space(t.config, t.look);
  return space->empty() ? std::string() : t.look;
}

}  // namespace

std::string look_process_space(const std::string& config, const std::string& look) {
  std::ifstream in(config);
  if (!in) throw Error("colour management: cannot read the OpenColorIO config '" + config + "'");
  // The `looks:` list, in block style (`name:` and `process_space:` lines) or flow style.
  static const std::regex name_re(R"(\bname:\s*([^,}]+))"),
      space_re(R"(\bprocess_space:\s*([^,}]+))");
  bool in_looks = false;
  std::string name, space;
  auto found = [&] { return trim(name) == look; };
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] != ' ' && line[0] != '\t' && line[0] != '-' && line[0] != '#') {
      if (in_looks && found()) return trim(space);
      in_looks = line.rfind("looks:", 0) == 0;
      name.clear(), space.clear();
      continue;
    }
    if (!in_looks) continue;
    if (line.find("!<Look>") != std::string::npos) {
      if (found()) return trim(space);
      name.clear(), space.clear();
    }
    std::smatch m;
    if (std::regex_search(line, m, name_re) && name.empty()) name = m[1];
    if (std::regex_search(line, m, space_re)) space = m[1];
  }
  return in_looks && found() ? trim(space) : std::string();
}

void check_display_transform(const DisplayTransform& t) {
  OIIO::ColorConfig& c = config_of(t.config);
  auto displays = c.getDisplayNames();
  if (std::find(displays.begin(), displays.end(), t.display) == displays.end())
    throw Error("colour management: display device '" + t.display + "' is not in " + t.config +
                " (it has " + joined(displays) + ")");
  auto views = c.getViewNames(t.display);
  if (std::find(views.begin(), views.end(), t.view) == views.end())
    throw Error("colour management: view transform '" + t.view + "' is not a view of display '" +
                t.display + "' in " + t.config + " (it has " + joined(views) + ")");
  if (!t.look.empty() && t.look != "None") {
    auto looks = c.getLookNames();
    if (std::find(looks.begin(), looks.end(), t.look) == looks.end())
      throw Error("colour management: look '" + t.look + "' is not in " + t.config + " (it has " +
                  joined(looks) + ")");
  }
  if (!std::isfinite(t.exposure) || !std::isfinite(t.gamma) || t.gamma <= 0)
    throw Error(fmt::format(
        "colour management: exposure {} and gamma {} are not usable (gamma must be positive)",
        t.exposure, t.gamma));
}

std::vector<float> display_values(const DisplayTransform& t, int width, int height, int channels,
                                  const std::vector<float>& linear) {
  using namespace OIIO;
  OIIO::ColorConfig& config = config_of(t.config);
  ImageSpec spec(width, height, channels, TypeDesc::FLOAT);
  if (channels == 4) spec.alpha_channel = 3;
  ImageBuf buf(spec);
  // Blender's order: straight colour (1/alpha, except at 0 and 1), then exposure in scene
  // linear, in float as Blender computes them.
  const float scale = t.exposure == 0.f ? 1.f : std::pow(2.f, t.exposure);
  std::vector<float> straight = linear;
  for (size_t p = 0; p < size_t(width) * height; ++p) {
    float* px = &straight[p * channels];
    const float a = channels == 4 ? px[3] : 1.f;
    const float inv = a != 0.f && a != 1.f ? 1.f / a : 1.f;
    for (int c = 0; c < 3; ++c) {
      if (inv != 1.f) px[c] *= inv;
      if (scale != 1.f) px[c] *= scale;
    }
  }
  buf.set_pixels(ROI::All(), TypeDesc::FLOAT, straight.data());

  // The look from scene linear to its process space, then the view from there (as Blender
  // builds its processor; OCIO's own looks-with-a-view pipeline gives other values).
  std::string from = "scene_linear", space;
  std::string look = applied_look(t, &space);
  if (!look.empty()) {
    ImageBuf looked;
    if (!ImageBufAlgo::ociolook(looked, buf, look, from, space, /*unpremult=*/false,
                                /*inverse=*/false, "", "", &config))
      throw Error("colour management: look '" + look + "': " + looked.geterror());
    buf = std::move(looked);
    from = space;
  }
  ImageBuf shown;
  if (!ImageBufAlgo::ociodisplay(shown, buf, t.display, t.view, from, "", /*unpremult=*/false, "",
                                 "", &config))
    throw Error("colour management: display '" + t.display + "', view '" + t.view +
                "': " + shown.geterror());
  std::vector<float> out(linear.size());
  shown.get_pixels(ROI::All(), TypeDesc::FLOAT, out.data());
  if (t.gamma != 1.f) {
    const float exponent = 1.f / std::max(FLT_EPSILON, t.gamma);
    for (size_t p = 0; p < size_t(width) * height; ++p)
      for (int c = 0; c < 3; ++c) {
        float& v = out[p * channels + c];
        v = std::pow(std::max(0.f, v), exponent);
      }
  }
  return out;
}

std::uint16_t quantise(float v, int bits) {
  const float top = bits == 16 ? 65535.f : 255.f;
  if (!(v > 0.f)) return 0;  // also NaN
  if (v > 1.f - 0.5f / top) return std::uint16_t(top);
  return std::uint16_t(top * v + 0.5f);
}

EncodedImage encode_display(const DisplayTransform& t, int width, int height, int channels,
                            const std::vector<float>& linear, int bits, bool tiff) {
  std::vector<float> shown = display_values(t, width, height, channels, linear);
  EncodedImage img;
  img.associated_alpha = tiff && bits == 16 && channels == 4;
  img.values.resize(shown.size());
  for (size_t p = 0; p < size_t(width) * height; ++p) {
    const float* px = &shown[p * channels];
    const float a = channels == 4 ? px[3] : 1.f;
    // Blender premultiplies its float buffer again after the view, except at alpha 0 and 1.
    const bool premultiply = img.associated_alpha && a != 0.f && a != 1.f;
    for (int c = 0; c < channels; ++c)
      img.values[p * channels + c] = quantise(c < 3 && premultiply ? px[c] * a : px[c], bits);
  }
  return img;
}

}  // namespace dispatcher
