// Engine "povray": runs POV-Ray 3.7 on each bucket's region and crops the partial image.
#pragma once

#include "adapters/engine.h"

#include <memory>
#include <vector>

namespace dispatcher::povray {

const std::vector<OptionSpec>& options();
std::unique_ptr<Engine> make_engine();
void check_installed();  // throws Error when povray (or bwrap, for the sandbox) is missing

}  // namespace dispatcher::povray
