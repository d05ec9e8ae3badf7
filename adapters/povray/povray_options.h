// The [povray] table and how it maps onto POV-Ray's own options, checked before any bucket.
#pragma once

#include "adapters/engine.h"

#include <string>
#include <vector>

namespace dispatcher::povray {

const std::vector<OptionSpec>& options();

// What the options add up to, as far as cutting the frame is concerned.
struct Settings {
  bool antialias = false;
  int method = 1;                 // +AM
  int block_size = 32;            // +BS: the render-block grid regions must snap to under method 1
  std::vector<std::string> args;  // POV-Ray options for every bucket (quality, AA, user's own)
};

// Throws Error naming the offending entry of `options = [...]` and what is allowed.
Settings settings_from(const OptionValues& values);

}  // namespace dispatcher::povray
