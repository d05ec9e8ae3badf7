// POV-Ray 3.7's reserved words. A word in this list that the built-in subset does not handle
// where it appears gets "outside the built-in engine's subset (try --engine povray)"; any
// other unknown word is an unknown identifier (most likely a typo or a missing #include).
#pragma once

#include <string>

namespace dispatcher::builtin {

bool is_povray_keyword(const std::string& word);

// The message suffix for a keyword outside the subset.
inline const char* outside_subset() {
  return " is outside the built-in engine's subset (try --engine povray)";
}

}  // namespace dispatcher::builtin
