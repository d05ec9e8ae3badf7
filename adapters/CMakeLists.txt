# Engines. Each folder builds a static library; registry.cpp ties them to their names.
# Engine subprocesses (posix_spawn, never a shell) and the bubblewrap sandbox.
add_library(dispatcher_process STATIC process/process.cpp process/memory.cpp process/sandbox.cpp)
target_include_directories(dispatcher_process PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dispatcher_process PUBLIC dispatcher_base)

add_subdirectory(builtin)
add_subdirectory(povray)
add_subdirectory(blender)

add_library(dispatcher_adapters STATIC registry.cpp)
target_include_directories(dispatcher_adapters PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dispatcher_adapters PUBLIC
  dispatcher_builtin dispatcher_povray dispatcher_blender dispatcher_process)
