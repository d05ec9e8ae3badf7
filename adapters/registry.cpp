// Engine names, their option tables and their constructors.
#include "adapters/blender/blender_engine.h"
#include "adapters/builtin/builtin_engine.h"
#include "adapters/engine.h"
#include "adapters/povray/povray_engine.h"

namespace dispatcher {

namespace {
struct Entry {
  const char* name;
  const std::vector<OptionSpec>& (*options)();
  std::unique_ptr<Engine> (*make)();
  void (*check_installed)();
};

const std::vector<Entry>& entries() {
  static const std::vector<Entry> all{
      {"builtin", builtin::options, builtin::make_engine, [] {}},
      {"povray", povray::options, povray::make_engine, povray::check_installed},
      {"blender", blender::options, blender::make_engine, blender::check_installed},
  };
  return all;
}

const Entry& entry(const std::string& name) {
  for (auto& e : entries())
    if (name == e.name) return e;
  throw Error("unknown engine '" + name + "' (expected builtin, povray or blender)");
}
}  // namespace

const std::vector<std::string>& engine_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (auto& e : entries()) n.push_back(e.name);
    return n;
  }();
  return names;
}

const std::vector<OptionSpec>& engine_options(const std::string& engine) {
  return entry(engine).options();
}

void check_engine_installed(const std::string& engine) { entry(engine).check_installed(); }

std::unique_ptr<Engine> make_engine(const std::string& engine) { return entry(engine).make(); }

}  // namespace dispatcher
