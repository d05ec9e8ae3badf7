// Where a rank's povray processes run: a private directory (mode 0700, removed at the end) with
// its own povray.conf and an empty povray.ini, pointed at through HOME and POVINI, and, unless
// turned off, a bubblewrap sandbox that sees only the system's programs, the scene's directory,
// the include files and the private directory. POV-Ray 3.7.0.10 reads povray.conf's
// [File I/O Security] level wrongly and then restricts no file access (measured: a scene wrote
// to /var/tmp under "restricted"), so the sandbox is what keeps an untrusted scene in.
#pragma once

#include "adapters/process/process.h"

#include <filesystem>
#include <string>
#include <vector>

namespace dispatcher::povray {

class Sandbox {
public:
  Sandbox(const std::filesystem::path& scene_dir, const std::filesystem::path& include_dir,
          bool enabled);  // throws Error (no bwrap, cannot make the directory)
  ~Sandbox();
  Sandbox(const Sandbox&) = delete;
  Sandbox& operator=(const Sandbox&) = delete;

  const std::filesystem::path& private_dir() const { return dir_; }
  bool enabled() const { return enabled_; }
  // How to run `argv` inside: environment, working directory and the bwrap prefix.
  ProcessSpec wrap(const std::vector<std::string>& argv) const;

private:
  std::filesystem::path scene_dir_, include_dir_, dir_;
  bool enabled_;
};

}  // namespace dispatcher::povray
