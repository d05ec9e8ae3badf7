#include "adapters/process/sandbox.h"

#include "adapters/engine.h"

#include <cstdlib>
#include <fstream>

namespace dispatcher::povray {
namespace fs = std::filesystem;

Sandbox::Sandbox(const fs::path& scene_dir, const fs::path& include_dir, bool enabled)
    : scene_dir_(fs::weakly_canonical(scene_dir)), include_dir_(include_dir), enabled_(enabled) {
  if (enabled_ && find_on_path("bwrap").empty())
    throw Error(
        "engine 'povray': the sandbox needs bubblewrap (apt-get install bubblewrap); "
        "[povray] sandbox = false runs scenes unconfined");
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern =
      (fs::path(tmp && *tmp ? tmp : "/tmp") / "dispatcher-povray-XXXXXX").string();
  if (!mkdtemp(pattern.data()))  // mode 0700
    throw Error("cannot make a private directory for POV-Ray under " + pattern);
  dir_ = pattern;
  fs::create_directories(dir_ / ".povray" / "3.7");
  std::ofstream conf(dir_ / ".povray" / "3.7" / "povray.conf");
  conf << "; Written by dispatcher for one rank's renders.\n"
       << "[File I/O Security]\nrestricted\n"
       << "[Shellout Security]\nforbidden\n"
       << "[Permitted Paths]\n"
       << "read* = \"" << scene_dir_.string() << "\"\n"
       << "read* = \"" << include_dir_.string() << "\"\n"
       << "read+write* = \"" << dir_.string() << "\"\n";
  std::ofstream(dir_ / "povray.ini") << "; no user or current-directory settings\n";
}

Sandbox::~Sandbox() {
  std::error_code ec;
  fs::remove_all(dir_, ec);
}

ProcessSpec Sandbox::wrap(const std::vector<std::string>& argv) const {
  ProcessSpec spec;
  spec.cwd = dir_;
  spec.env = {{"HOME", dir_.string()}, {"POVINI", (dir_ / "povray.ini").string()}};
  if (!enabled_) {
    spec.argv = argv;
    return spec;
  }
  std::vector<std::string> a{"bwrap", "--ro-bind", "/usr", "/usr"};
  // The top-level program directories, as links into /usr (merged /usr) or as they are.
  for (const char* top : {"/bin", "/sbin", "/lib", "/lib32", "/lib64"}) {
    std::error_code ec;
    if (fs::is_symlink(top, ec))
      a.insert(a.end(), {"--symlink", fs::read_symlink(top).string(), top});
    else if (fs::is_directory(top, ec))
      a.insert(a.end(), {"--ro-bind", top, top});
  }
  for (const char* etc : {"/etc/povray", "/etc/ld.so.cache", "/etc/alternatives"})
    if (fs::exists(etc)) a.insert(a.end(), {"--ro-bind", etc, etc});
  a.insert(a.end(), {"--ro-bind", scene_dir_.string(), scene_dir_.string(), "--ro-bind",
                     include_dir_.string(), include_dir_.string(), "--bind", dir_.string(),
                     dir_.string(), "--proc", "/proc", "--dev", "/dev", "--unshare-all",
                     "--die-with-parent", "--new-session", "--chdir", dir_.string(), "--"});
  a.insert(a.end(), argv.begin(), argv.end());
  spec.argv = a;
  return spec;
}

}  // namespace dispatcher::povray
