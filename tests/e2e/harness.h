// Runs the real programs (dispatcher, mpirun) as a user would, with an argument vector.
#pragma once

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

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

// Runs argv in cwd; `env` entries are set (an empty value unsets) for the child.
inline Result run(const std::vector<std::string>& argv, const fs::path& cwd,
                  const std::vector<std::pair<std::string, std::string>>& env = {}) {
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
  std::vector<std::string> vars;
  for (char** e = environ; *e; ++e) {
    std::string kv = *e;
    bool replaced = false;
    for (auto& [k, v] : env) replaced |= kv.rfind(k + "=", 0) == 0;
    if (!replaced) vars.push_back(kv);
  }
  for (auto& [k, v] : env)
    if (!v.empty()) vars.push_back(k + "=" + v);
  std::vector<char*> envp;
  for (auto& v : vars) envp.push_back(v.data());
  envp.push_back(nullptr);
  fs::path old = fs::current_path();
  fs::current_path(cwd);
  pid_t pid = 0;
  Result r;
  if (posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), envp.data()) == 0) {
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

const fs::path kBinary = DISPATCHER_BINARY;
const fs::path kSource = DISPATCHER_SOURCE_DIR;

inline std::vector<std::string> mpirun(int np) {
#ifdef E2E_MPICH  // MPICH's Hydra oversubscribes and runs as root as it is
  return {E2E_MPIEXEC, "-n", std::to_string(np)};
#else
  std::vector<std::string> a{"mpirun", "--oversubscribe", "-np", std::to_string(np)};
  if (geteuid() == 0) a.push_back("--allow-run-as-root");
  return a;
#endif
}

inline std::vector<std::string> operator+(std::vector<std::string> a,
                                          const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// A fresh directory per test (kept when the test fails, for a look), and the dispatcher.
struct DispatcherTest : ::testing::Test {
  fs::path dir;
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("e2e_" + std::to_string(getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir);
  }
  // dispatcher render ARGS..., under mpirun with `np` ranks (0: no mpirun at all).
  Result render(int np, const std::vector<std::string>& args,
                const std::vector<std::pair<std::string, std::string>>& env = {}) {
    std::vector<std::string> argv = np ? mpirun(np) : std::vector<std::string>{};
    argv.push_back(kBinary.string());
    argv.push_back("render");
    argv.insert(argv.end(), args.begin(), args.end());
    return run(argv, dir, env);
  }
  void write(const std::string& name, const std::string& text) {
    fs::create_directories((dir / name).parent_path());
    std::ofstream(dir / name) << text;
  }
};

}  // namespace e2e
