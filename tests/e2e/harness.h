// Runs the real programs (dispatcher, mpirun) as a user would, with an argument vector.
#pragma once

#include <OpenImageIO/imageio.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace e2e {
namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out, err;
};

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline Result run(const std::vector<std::string>& argv, const fs::path& cwd) {
  static int counter = 0;
  fs::path out = cwd / (".run" + std::to_string(++counter) + ".out");
  fs::path err = cwd / (".run" + std::to_string(counter) + ".err");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  fs::path old = fs::current_path();
  fs::current_path(cwd);
  pid_t pid = 0;
  Result r;
  if (posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ) == 0) {
    int status = 0;
    waitpid(pid, &status, 0);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  fs::current_path(old);
  posix_spawn_file_actions_destroy(&fa);
  r.out = slurp(out);
  r.err = slurp(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<float> pixels;
  bool ok() const { return width > 0; }
};

inline Image read_image(const fs::path& p) {
  Image img;
  auto in = OIIO::ImageInput::open(p.string());
  if (!in) return img;
  img.width = in->spec().width, img.height = in->spec().height;
  img.channels = in->spec().nchannels;
  img.pixels.resize(size_t(img.width) * img.height * img.channels);
  in->read_image(0, 0, 0, img.channels, OIIO::TypeDesc::FLOAT, img.pixels.data());
  return img;
}

}  // namespace e2e
