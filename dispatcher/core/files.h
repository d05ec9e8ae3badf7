// Small file-system helpers shared by every writer.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace dispatcher {

// The extension in lower case, with its dot (".png"), or empty.
std::string lower_extension(const std::filesystem::path& path);

// True when `path` lies inside the directory `dir` (lexically: both should be absolute and
// normal).
bool is_within(const std::filesystem::path& path, const std::filesystem::path& dir);

// Writes `path` through `write` (which gets a temporary name beside it) and renames it into
// place, so a failure never leaves a broken file nor destroys an earlier one. Makes missing
// directories. Throws Error naming the path.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);
void write_text_atomically(const std::filesystem::path& path, const std::string& text);

// A path as a user should read it: relative to the current directory when it lies inside it
// ("out/demo.png", not "jobs/../out/demo.png"), else absolute; symbolic links are followed.
std::string display_path(const std::filesystem::path& path);

}  // namespace dispatcher
