// Engine-specific keys ([builtin], [povray], [blender] tables). Engines declare them; the job
// parser validates them generically, and --help prints them.
#pragma once

#include <map>
#include <string>
#include <variant>
#include <vector>

namespace dispatcher {

using OptionValue = std::variant<bool, long long, double, std::string, std::vector<std::string>>;

struct OptionSpec {
  // FloatOrOff: a number, or the string "off" (kept as the string "off").
  enum class Type { Bool, Int, Float, String, StringList, FloatOrOff };
  std::string key;
  Type type = Type::String;
  std::string help;
  OptionValue default_value;
  double min = -1e300, max = 1e300;  // for Int and Float
  std::vector<std::string> choices;  // for String, when not empty
};

struct OptionValues {
  std::map<std::string, OptionValue> values;
  bool get_bool(const std::string& key) const { return std::get<bool>(values.at(key)); }
  long long get_int(const std::string& key) const { return std::get<long long>(values.at(key)); }
  double get_float(const std::string& key) const { return std::get<double>(values.at(key)); }
  const std::string& get_string(const std::string& key) const {
    return std::get<std::string>(values.at(key));
  }
  const std::vector<std::string>& get_list(const std::string& key) const {
    return std::get<std::vector<std::string>>(values.at(key));
  }
};

}  // namespace dispatcher
