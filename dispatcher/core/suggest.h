// "Did you mean": the known name nearest to a misspelt one.
#pragma once

#include <string>
#include <vector>

namespace dispatcher {

std::size_t edit_distance(const std::string& a, const std::string& b);

// The known name within edit distance 2 of `word`, or empty (the first of the nearest).
std::string nearest_name(const std::string& word, const std::vector<std::string>& known);

// " (did you mean 'x'?)" for the known name nearest to `key`, or empty when none is near.
std::string suggestion(const std::string& key, const std::vector<std::string>& known);

}  // namespace dispatcher
