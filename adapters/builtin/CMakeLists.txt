# The built-in renderer for a subset of POV-Ray's scene language (see SUBSET.md): a path
# tracer and POV-Ray's classic illumination model over one scene description.
add_library(dispatcher_builtin STATIC
  builtin_engine.cpp
  bvh.cpp
  camera.cpp
  classic.cpp
  csg.cpp
  emitters.cpp
  expressions.cpp
  image_map.cpp
  integrator.cpp
  keywords.cpp
  macros.cpp
  object_syntax.cpp
  parser.cpp
  patterns.cpp
  photon_map.cpp
  sampling.cpp
  scene_syntax.cpp
  shapes.cpp
  texture_syntax.cpp
  tile_renderer.cpp
  tokenizer.cpp
  torus.cpp
  world.cpp)
target_include_directories(dispatcher_builtin PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(dispatcher_builtin PUBLIC cxx_std_20)
target_link_libraries(dispatcher_builtin PUBLIC Threads::Threads PRIVATE OpenImageIO::OpenImageIO)

# OFF compiles the path integrator without lens, area-light points, transparency, emitter
# sampling, photon map and clamp (scripts/bench-features measures a plain scene against it).
option(BUILTIN_FULL_TRANSPORT "path model with every transport feature" ON)
if(NOT BUILTIN_FULL_TRANSPORT)
  target_compile_definitions(dispatcher_builtin PUBLIC BUILTIN_STRIPPED_TRANSPORT)
endif()

# scripts/bench-photons: the caustic map built on every rank against broadcast from the master
# (a benchmark, not part of the engine, which knows nothing of MPI).
add_executable(bench_photon_map EXCLUDE_FROM_ALL ${PROJECT_SOURCE_DIR}/scripts/bench_photon_map.cpp)
target_link_libraries(bench_photon_map PRIVATE dispatcher_builtin MPI::MPI_CXX)
