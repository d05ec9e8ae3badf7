#include "dispatcher/run/scene_defaults.h"

#include "dispatcher/run/render_run.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace dispatcher {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool display_referred(const fs::path& output) {
  std::string e = output.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  return e != ".exr";
}

std::string frames_text(const std::vector<int>& f) {
  if (f.empty()) return "none";
  bool run = true;
  for (size_t i = 1; i < f.size(); ++i) run &= f[i] == f[i - 1] + 1;
  if (f.size() == 1) return fmt::format("{}", f[0]);
  if (run) return fmt::format("{}-{}", f.front(), f.back());
  return fmt::format("{}", fmt::join(f, ","));
}

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

template <class T>
void put(json& j, const char* key, const std::optional<T>& v) {
  if (v) j[key] = *v;
}
template <class T>
void get(const json& j, const char* key, std::optional<T>& v) {
  if (j.contains(key)) v = j[key].get<T>();
}

}  // namespace

std::string to_text(const SceneDefaults& d) {
  json j;
  put(j, "width", d.width), put(j, "height", d.height), put(j, "spp", d.spp);
  put(j, "bit_depth", d.bit_depth), put(j, "frame", d.frame);
  j["frames"] = d.frames;
  if (d.display)
    j["display"] = {{"config", d.display->config},     {"display", d.display->display},
                    {"view", d.display->view},         {"look", d.display->look},
                    {"exposure", d.display->exposure}, {"gamma", d.display->gamma},
                    {"dither", d.display->dither}};
  j["display_refusal"] = d.display_refusal;
  j["property"] = d.property;
  j["notes"] = d.notes;
  return j.dump();
}

SceneDefaults scene_defaults_from_text(const std::string& text) {
  json j = json::parse(text);
  SceneDefaults d;
  get(j, "width", d.width), get(j, "height", d.height), get(j, "spp", d.spp);
  get(j, "bit_depth", d.bit_depth), get(j, "frame", d.frame);
  d.frames = j.value("frames", std::vector<int>{});
  if (j.contains("display")) {
    const json& t = j["display"];
    d.display = DisplayTransform{t["config"],
                                 t["display"],
                                 t["view"],
                                 t["look"],
                                 t["exposure"].get<float>(),
                                 t["gamma"].get<float>(),
                                 t.value("dither", 0.f)};
  }
  d.display_refusal = j.value("display_refusal", "");
  d.property = j.value("property", std::map<std::string, std::string>{});
  d.notes = j.value("notes", std::vector<std::string>{});
  return d;
}

std::vector<std::string> apply_scene_defaults(Job& job, const SceneDefaults& d) {
  std::vector<std::string> notes = d.notes;
  const std::string file = job.scene.filename().string();
  std::vector<std::string> taken, kept;  // from the file; the user's over the file's
  auto property = [&](const std::string& key) {
    auto it = d.property.find(key);
    return it == d.property.end() ? std::string() : " (" + it->second + ")";
  };
  auto fill = [&](const std::string& key, int& value, const std::optional<int>& from_file) {
    if (!from_file) return;
    if (!job.is_set(key)) {
      value = *from_file;
      job.from_scene[key] = d.property.count(key) ? d.property.at(key) : "the file";
      taken.push_back(fmt::format("{} {}{}", key, value, property(key)));
    } else if (value != *from_file) {
      kept.push_back(
          fmt::format("{} {} ({}; the file says {})", key, value, job.set_at.at(key), *from_file));
    }
  };
  fill("width", job.width, d.width);
  fill("height", job.height, d.height);
  if (taken.size() == 2 && job.from_scene["width"] == job.from_scene["height"])  // one entry
    taken = {fmt::format("{}x{}{}", job.width, job.height, property("width"))};
  fill("spp", job.spp, d.spp);
  fill("bit_depth", job.bit_depth, d.bit_depth);

  if (job.frames_from_scene) {
    if (d.frames.empty())
      throw Error((job.is_set("frames") ? job.set_at.at("frames") + ": " : "") +
                  "key 'frames': the engine '" + job.engine + "' cannot read a frame range from " +
                  file + "; give one (e.g. 1-24)");
    job.frames = d.frames;
    job.from_scene["frames"] = d.property.count("frames") ? d.property.at("frames") : "its range";
    taken.push_back("frames " + frames_text(job.frames) + property("frames"));
  } else if (d.frame) {
    if (!job.is_set("frames")) {
      job.frames = {*d.frame};
      job.from_scene["frames"] = d.property.count("frame") ? d.property.at("frame") : "its frame";
      taken.push_back(fmt::format("frame {}{}", *d.frame, property("frame")));
    } else if (job.frames != std::vector<int>{*d.frame}) {
      kept.push_back(fmt::format("frames {} ({}; the file's current frame is {})",
                                 frames_text(job.frames), job.set_at.at("frames"), *d.frame));
    }
  }
  job.name_frames();

  job.display.reset();
  if (display_referred(job.output)) {
    if (!d.display_refusal.empty())
      throw Error(file + ": " + d.display_refusal +
                  "; write .exr (linear, no view transform) or "
                  "change the setting in the file");
    if (d.display) {
      job.display = d.display;
      const DisplayTransform& t = *d.display;
      std::ostringstream s;
      s << "display '" << t.display << "', view '" << t.view << "'";
      if (!t.look.empty() && t.look != "None") s << ", look '" << t.look << "'";
      if (t.exposure != 0) s << ", exposure " << t.exposure;
      if (t.gamma != 1) s << ", gamma " << t.gamma;
      taken.push_back("colour management: " + s.str() + property("display"));
      if (t.dither > 0 && job.bit_depth == 8)
        notes.push_back(file + ": dither (render.dither_intensity " + number(t.dither) +
                        ") is not applied: Blender adds its noise to 8-bit output, the "
                        "dispatcher writes the frame without it (0 in the file gives "
                        "Blender's pixels exactly)");
    }
  }
  if (!taken.empty()) {
    std::string s;
    for (auto& t : taken) s += (s.empty() ? "" : ", ") + t;
    notes.insert(notes.begin(), "from " + file + ": " + s);
  }
  if (!kept.empty()) {
    std::string s;
    for (auto& k : kept) s += (s.empty() ? "" : ", ") + k;
    notes.push_back("the job's own values win over " + file + "'s: " + s);
  }
  return notes;
}

std::string adopt_scene_defaults(Job& job, EngineJob& ej, Engine& engine, const Communicator& comm,
                                 bool verbose) {
  // The first worker asks its engine (whose process it keeps for the buckets); rank 0 of several
  // renders nothing and starts no engine (a Blender start is ~1 s of CPU the workers need).
  const int rank = comm.rank(), asker = comm.size() > 1 ? 1 : 0;
  if (rank != 0 || asker == 0) engine.start_early(ej);
  std::string text;
  if (rank == asker) {
    try {
      SceneDefaults d = engine.scene_defaults(ej, true);
      Job trial = job;  // fails here, once, rather than on every rank
      apply_scene_defaults(trial, d);
      text = to_text(d);
    } catch (const Error& e) {
      text = json{{"error", e.what()}}.dump();
    }
  }
  comm.broadcast(text, asker);
  json answer = json::parse(text);
  if (answer.contains("error")) return answer["error"].get<std::string>();
  std::vector<std::string> notes;
  try {
    notes = apply_scene_defaults(job, scene_defaults_from_text(text));
  } catch (const Error& e) {
    return e.what();  // not reached: rank 0 tried the same
  }
  if (rank == 0 && verbose)
    for (auto& n : notes) std::fprintf(stderr, "dispatcher: %s\n", n.c_str());
  ej = engine_job(job, ej.threads);
  return {};
}

}  // namespace dispatcher
