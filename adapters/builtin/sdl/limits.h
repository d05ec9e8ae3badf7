// The front end's limits. Each turns input that would otherwise run away (an include cycle,
// a macro calling itself forever, a loop whose condition never becomes false, a scene that
// generates objects without end) into an error with a location, within bounded time and
// memory: at the defaults, a few seconds and a few hundred megabytes at most. SUBSET.md lists
// them for users; Parser::limits lets tools and tests choose others.
#pragma once

#include <cstddef>

namespace dispatcher::builtin {

struct ParserLimits {                    // (the counts are for one parse)
  std::size_t include_depth = 64;        // nested #include files
  std::size_t macro_depth = 200;         // nested macro calls (recursion)
  long loop_iterations = 1'000'000;      // iterations of one #while or #for
  long long tokens = 50'000'000;         // tokens read in one parse, loops and macros included
  long long objects = 200'000;           // objects (shapes and CSG nodes) in a scene
  long long mesh_triangles = 4'000'000;  // triangles of all meshes together
  long long value_nodes = 1'000'000;     // shapes, CSG nodes and patterns in one declared value
  std::size_t string_length = 1 << 20;   // characters of a string expression
  long long string_characters = 100'000'000;  // characters of all string expressions together
  int nesting = 256;                          // nested braces, parentheses and directives
  long long array_elements = 10'000'000;      // elements of all arrays declared together
  long long spline_points = 1'000'000;        // points of one prism, lathe or sor
};

}  // namespace dispatcher::builtin
