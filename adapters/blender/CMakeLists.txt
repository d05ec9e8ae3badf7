# The Blender engine: drives one long-lived `blender` per rank; worker.py is its Python side.
include(GNUInstallDirs)

add_library(dispatcher_blender STATIC
  blend_export.cpp
  blender_border.cpp
  blender_engine.cpp
  blender_process.cpp
  exr_tile.cpp)
target_include_directories(dispatcher_blender PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(dispatcher_blender PUBLIC cxx_std_20)
target_link_libraries(dispatcher_blender PUBLIC
  dispatcher_process nlohmann_json::nlohmann_json)
# Where the engine looks for its worker script: beside the installed binary first (found at run
# time), then the source tree (a build tree), then the configured install prefix.
target_compile_definitions(dispatcher_blender PRIVATE
  DISPATCHER_BLENDER_WORKER_SOURCE="${CMAKE_CURRENT_SOURCE_DIR}/worker.py"
  DISPATCHER_BLENDER_WORKER_INSTALLED="${CMAKE_INSTALL_FULL_DATADIR}/dispatcher/blender_worker.py"
  DISPATCHER_EXPORT_SCRIPT_SOURCE="${CMAKE_CURRENT_SOURCE_DIR}/blend_to_scene.py"
  DISPATCHER_EXPORT_SCRIPT_INSTALLED="${CMAKE_INSTALL_FULL_DATADIR}/dispatcher/blend_to_scene.py")

install(FILES worker.py DESTINATION ${CMAKE_INSTALL_DATADIR}/dispatcher RENAME blender_worker.py)
install(FILES blend_to_scene.py DESTINATION ${CMAKE_INSTALL_DATADIR}/dispatcher)
