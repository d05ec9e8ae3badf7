# The built-in renderer for a subset of POV-Ray's scene language (see SUBSET.md): a path
# tracer and POV-Ray's classic illumination model over one scene description.
add_library(dispatcher_builtin STATIC
  builtin_engine.cpp
  sdl/blob_syntax.cpp
  sdl/julia_fractal_syntax.cpp
  geometry/julia_fractal.cpp
  sdl/bicubic_patch_syntax.cpp
  geometry/bicubic_patch.cpp
  geometry/blob.cpp
  geometry/bvh.cpp
  geometry/embree_triangles.cpp
  render/camera.cpp
  render/classic.cpp
  geometry/csg.cpp
  render/emitters.cpp
  sdl/expressions.cpp
  sdl/font.cpp
  sdl/function_syntax.cpp
  sdl/isosurface_syntax.cpp
  geometry/function.cpp
  geometry/isosurface.cpp
  render/image_map.cpp
  render/integrator.cpp
  render/media.cpp
  sdl/media_syntax.cpp
  render/microfacet.cpp
  sdl/keywords.cpp
  sdl/macros.cpp
  sdl/object_syntax.cpp
  sdl/parser.cpp
  geometry/polygon.cpp
  geometry/polynomial.cpp
  geometry/glyph.cpp
  geometry/height_field.cpp
  render/height_image.cpp
  render/patterns.cpp
  render/photon_map.cpp
  render/sampling.cpp
  sdl/scene_syntax.cpp
  geometry/shapes.cpp
  geometry/spline_curve.cpp
  geometry/swept.cpp
  sdl/texture_syntax.cpp
  render/tile_renderer.cpp
  sdl/tokenizer.cpp
  sdl/trace_syntax.cpp
  geometry/torus.cpp
  render/world.cpp)
target_include_directories(dispatcher_builtin PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(dispatcher_builtin PUBLIC cxx_std_20)
find_package(Freetype REQUIRED)
target_link_libraries(dispatcher_builtin PUBLIC dispatcher_base Threads::Threads PRIVATE Freetype::Freetype embree)

# OFF compiles the path integrator without lens, area-light points, transparency, emitter
# sampling, photon map and clamp (scripts/bench-features measures a plain scene against it).
option(BUILTIN_FULL_TRANSPORT "path model with every transport feature" ON)
if(NOT BUILTIN_FULL_TRANSPORT)
  target_compile_definitions(dispatcher_builtin PUBLIC BUILTIN_STRIPPED_TRANSPORT)
endif()
