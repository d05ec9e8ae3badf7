// What a POV-Ray scene uses, read from its text (the scene and the files it #includes): the
// features that decide how it can be split (radiosity, and what makes POV-Ray itself differ
// from one render to another), before any povray process runs.
#pragma once

#include <filesystem>
#include <set>
#include <string>
#include <vector>

namespace dispatcher::povray {

struct SceneScan {
  std::set<std::string> words;  // every keyword and identifier of the files read
  std::vector<std::filesystem::path> files;
  bool has(const std::string& word) const { return words.count(word) > 0; }
};

// Reads `scene` and, recursively, every `#include "name"` it can find in the scene's directory
// or `library`; a file that cannot be read or tokenized contributes what was read of it.
SceneScan scan_scene(const std::filesystem::path& scene, const std::filesystem::path& library);

// One note per feature the scan found that makes a dispatched frame differ from one `povray`
// render of it (the feature and why). `threads`: POV-Ray threads per bucket.
std::vector<std::string> split_notes(const SceneScan& scan, int threads);

}  // namespace dispatcher::povray
