// The built-in engine's SDL front end (tokenizer, parser, expressions, macros, #include) on
// arbitrary input; it parses, never renders. The input is a scene, optionally followed by
// files it may #include, each after a line "//@file NAME"; they and POV-Ray's include library
// form the parser's in-memory file set, so nothing is read from disk while fuzzing.
#include "adapters/builtin/sdl/parser.h"
#include "dispatcher/core/errors.h"

#include <cctype>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace dispatcher::builtin;

namespace {

const std::string kLibrary = "/usr/share/povray-3.7/include";

std::map<fs::path, std::string> library() {
  std::map<fs::path, std::string> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(kLibrary, ec)) {
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    files[e.path().lexically_normal()] = s.str();
  }
  return files;
}

// One parse's bounds while fuzzing. The defaults let a runaway scene run for seconds (a loop of
// a million iterations, 50 million tokens); a fuzz input is at most 4 KB, and these keep its
// parse short whatever it does, while POV-Ray's example scenes (the seeds, for a 32x24 image:
// some loop over its pixels) parse within them. A limit hit is the same error with a
// location as at the defaults.
ParserLimits fuzz_limits() {
  ParserLimits l;
  l.loop_iterations = 10'000;
  l.tokens = 1'000'000;
  l.objects = 20'000;
  l.mesh_triangles = 100'000;
  l.value_nodes = 20'000;
  l.string_length = 1 << 16;
  l.string_characters = 1'000'000;
  return l;
}

// "FILE:LINE:COLUMN: " with FILE one the parser read: every parse error says where.
bool has_location(const std::string& message, const std::map<fs::path, std::string>& files) {
  auto located = [&](const std::string& file) {
    if (message.compare(0, file.size() + 1, file + ":") != 0) return false;
    std::size_t at = file.size() + 1, digits = 0;
    for (int field = 0; field < 2; ++field, ++at) {
      for (digits = 0; at < message.size() && std::isdigit(static_cast<unsigned char>(message[at]));
           ++at)
        ++digits;
      if (!digits || at >= message.size() || message[at] != ':') return false;
    }
    return at < message.size() && message[at] == ' ';
  };
  if (located("scene.pov")) return true;
  for (const auto& [path, text] : files)
    if (located(path.string())) return true;
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static std::map<fs::path, std::string> files = library();
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::string marker = "\n//@file ";
  std::size_t end = input.find(marker);
  const std::string scene = input.substr(0, end);
  std::vector<std::map<fs::path, std::string>::iterator> added;  // removed after the parse
  while (end != std::string::npos) {  // "//@file NAME\n" then its contents
    const std::size_t name = end + marker.size(), eol = input.find('\n', name);
    if (eol == std::string::npos) break;
    end = input.find(marker, eol);
    const fs::path path = fs::path(input.substr(name, eol - name)).lexically_normal();
    auto [it, fresh] = files.emplace(path, input.substr(eol + 1, end - std::min(end, eol + 1)));
    if (fresh) added.push_back(it);
  }
  Parser parser;
  parser.include_paths = {kLibrary};
  parser.files = &files;
  parser.limits = fuzz_limits();
  parser.set_image_size(32, 24);
  try {
    parser.parse_string(scene, "scene.pov", ".");
  } catch (const dispatcher::Error& e) {
    if (!has_location(e.what(), files)) {
      std::fprintf(stderr, "a parse error without file:line:column: %s\n", e.what());
      std::abort();
    }
  }
  for (auto it : added) files.erase(it);
  return 0;
}
