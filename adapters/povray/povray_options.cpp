#include "adapters/povray/povray_options.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <sstream>

namespace dispatcher::povray {

const std::vector<OptionSpec>& options() {
  using T = OptionSpec::Type;
  static const std::vector<OptionSpec> specs{
      {"antialias",
       T::FloatOrOff,
       "anti-aliasing threshold (+A), or \"off\"",
       std::string("off"),
       0,
       3,
       {}},
      {"antialias_method",
       T::Int,
       "sampling method (+AM): 1 non-recursive, 2 recursive, 3 adaptive",
       1LL,
       1,
       3,
       {}},
      {"antialias_depth", T::Int, "anti-aliasing depth (+R)", 3LL, 1, 9, {}},
      {"jitter", T::Bool, "jitter anti-aliasing samples (+J)", true, 0, 0, {}},
      {"quality", T::Int, "render quality (+Q)", 9LL, 0, 11, {}},
      {"options",
       T::StringList,
       "other POV-Ray options for every bucket, e.g. [\"+UL\", \"Declare=Detail=2\"]; output, "
       "region, "
       "size, display, thread and animation options are the dispatcher's",
       std::vector<std::string>{},
       0,
       0,
       {}},
      {"share_radiosity",
       T::Bool,
       "a scene with radiosity: one pretrace of the whole frame, its cache loaded by every bucket "
       "(+RFI), instead of a pretrace per bucket (seams)",
       true,
       0,
       0,
       {}},
      {"sandbox",
       T::Bool,
       "run povray in a bubblewrap sandbox that only sees the scene, the include files and a "
       "private directory (POV-Ray 3.7 does not enforce povray.conf's file restrictions)",
       true,
       0,
       0,
       {}},
  };
  return specs;
}

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool starts_with(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

// Switches (after + or -) that make sense per bucket, longest first.
const std::vector<std::string> kSwitches{"am", "bs", "mb", "mv", "ul", "uv",
                                         "su", "ur", "q",  "a",  "r",  "j"};
// Key=value options that make sense per bucket (lower case).
const std::vector<std::string> kKeys{"quality",         "antialias",       "antialias_threshold",
                                     "antialias_depth", "sampling_method", "jitter",
                                     "jitter_amount",   "antialias_gamma", "declare",
                                     "bounding",        "bounding_method", "bounding_threshold",
                                     "light_buffer",    "vista_buffer",    "split_unions",
                                     "remove_bounds",   "version",         "render_block_size",
                                     "file_gamma"};

bool truthy(const std::string& v) {
  std::string s = lower(v);
  return s == "on" || s == "true" || s == "yes" || s == "1" || s.empty();
}

[[noreturn]] void refuse(const std::string& opt, const std::string& why) {
  std::string keys;
  for (auto& k : kKeys) keys += (keys.empty() ? "" : ", ") + k;
  throw Error("key 'povray.options': '" + opt + "' " + why +
              " (allowed: +/-Q A AM R J BS MB MV UL UV SU UR, or Key=value with key one of " +
              keys + ")");
}

// Applies one option's effect on the settings that decide the bucket grid.
void track(Settings& s, const std::string& name, const std::string& value, bool plus) {
  try {
    if (name == "a" || name == "antialias" || name == "antialias_threshold") {
      s.antialias = name == "antialias" ? truthy(value) : (name == "a" ? plus : true);
    } else if (name == "am" || name == "sampling_method") {
      if (!value.empty()) s.method = std::stoi(value);
    } else if (name == "bs" || name == "render_block_size") {
      if (!value.empty()) s.block_size = std::stoi(value);
    }
  } catch (const std::exception&) {
    throw Error("key 'povray.options': '" + value + "' is not a number for " + name);
  }
}

}  // namespace

Settings settings_from(const OptionValues& v) {
  Settings s;
  s.args.push_back("+Q" + std::to_string(v.get_int("quality")));
  auto aa = v.values.at("antialias");
  if (auto* t = std::get_if<double>(&aa)) {
    std::ostringstream a;
    a << "+A" << *t;
    s.antialias = true;
    s.method = int(v.get_int("antialias_method"));
    s.args.push_back(a.str());
    s.args.push_back("+AM" + std::to_string(s.method));
    s.args.push_back("+R" + std::to_string(v.get_int("antialias_depth")));
    s.args.push_back(v.get_bool("jitter") ? "+J" : "-J");
  } else {
    s.args.push_back("-A");
  }
  for (const std::string& opt : v.get_list("options")) {
    if (opt.size() < 2) refuse(opt, "is not a POV-Ray option");
    if (opt[0] == '+' || opt[0] == '-') {
      std::string body = lower(opt.substr(1));
      auto it = std::find_if(kSwitches.begin(), kSwitches.end(),
                             [&](auto& sw) { return starts_with(body, sw); });
      if (it == kSwitches.end()) {
        if (!body.empty() && std::string("oiwhfdpvxcksel").find(body[0]) != std::string::npos)
          refuse(opt,
                 "is an output, input, size, region, display, thread or animation option, "
                 "which the dispatcher sets per bucket");
        refuse(opt, "is not an option the dispatcher passes to POV-Ray");
      }
      // "+AM2" is AM, not A with value "M2": the longest switch wins by list order.
      track(s, *it, body.substr(it->size()), opt[0] == '+');
    } else {
      auto eq = opt.find('=');
      if (eq == std::string::npos) refuse(opt, "is neither +X/-X nor Key=value");
      std::string key = lower(opt.substr(0, eq));
      if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end())
        refuse(opt, "sets '" + key + "', which the dispatcher does not pass per bucket");
      track(s, key, opt.substr(eq + 1), true);
    }
    s.args.push_back(opt);
  }
  if (s.block_size < 4 || s.block_size > 4096)
    throw Error(fmt::format(
        "key 'povray.options': render block size {} is out of range (4 to 4096)", s.block_size));
  return s;
}

}  // namespace dispatcher::povray
