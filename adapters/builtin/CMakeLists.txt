# The built-in path tracer for a subset of POV-Ray's scene language (see SUBSET.md).
add_library(dispatcher_builtin STATIC
  builtin_engine.cpp
  bvh.cpp
  camera.cpp
  expressions.cpp
  integrator.cpp
  keywords.cpp
  parser.cpp
  sampling.cpp
  scene_syntax.cpp
  shapes.cpp
  tile_renderer.cpp
  tokenizer.cpp
  world.cpp)
target_include_directories(dispatcher_builtin PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(dispatcher_builtin PUBLIC cxx_std_20)
target_link_libraries(dispatcher_builtin PUBLIC Threads::Threads)
