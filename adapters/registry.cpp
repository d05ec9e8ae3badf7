// Engine names, their option tables and their constructors.
#include "adapters/engine.h"
#include "adapters/builtin/builtin_engine.h"

namespace dispatcher {

const std::vector<std::string>& engine_names() {
  static const std::vector<std::string> names{"builtin"};
  return names;
}

const std::vector<OptionSpec>& engine_options(const std::string& engine) {
  if (engine == "builtin") return builtin::options();
  throw Error("unknown engine '" + engine + "'");
}

void check_engine_installed(const std::string&) {}

std::unique_ptr<Engine> make_engine(const std::string& engine) {
  if (engine == "builtin") return builtin::make_engine();
  throw Error("unknown engine '" + engine + "' (expected one of: builtin)");
}

}  // namespace dispatcher
