cmake_minimum_required(VERSION 3.20)
project(dispatcher VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
# Keep -O2 and assertions off; no -ffast-math: images must not depend on reassociation.
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG")

find_package(MPI REQUIRED COMPONENTS CXX)
# Open MPI (build/) or MPICH (build-mpich/, `scripts/setup --mpi mpich`: -DMPI_CXX_COMPILER=mpicxx.mpich).
if(MPI_CXX_LIB_NAMES MATCHES "mpich" OR MPI_CXX_COMPILER MATCHES "mpich")
  set(DISPATCHER_MPI mpich)
else()
  set(DISPATCHER_MPI openmpi)
endif()
message(STATUS "MPI: ${DISPATCHER_MPI}, ${MPIEXEC_EXECUTABLE}")
find_package(OpenImageIO REQUIRED)
# Debian's OpenImageIO config names /usr/include/opencv4 even without OpenCV installed.
foreach(target OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
  foreach(prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
    get_target_property(dirs ${target} ${prop})
    if(dirs)
      list(FILTER dirs EXCLUDE REGEX "opencv4")
      set_target_properties(${target} PROPERTIES ${prop} "${dirs}")
    endif()
  endforeach()
endforeach()
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
find_package(fmt REQUIRED)
# The live page's HTTP server (--serve): Debian's libcpp-httplib-dev, a compiled library whose
# flags (TLS, compression) must match the ones it was built with, so they come from pkg-config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

add_compile_options(-Wall -Wextra)

# libFuzzer harnesses (tests/fuzz, scripts/fuzz): clang, with every library instrumented for
# coverage and checked by AddressSanitizer and UndefinedBehaviorSanitizer (UB is a crash).
option(DISPATCHER_FUZZ "build the libFuzzer harnesses of tests/fuzz (clang only)" OFF)
if(DISPATCHER_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# The shared vocabulary (dispatcher/core): used by the engines and the dispatcher alike.
# Images are read with libpng and OpenEXR; OpenImageIO is loaded only where it is needed
# (dispatcher/core/oiio_module.h).
include(GNUInstallDirs)
find_package(PNG REQUIRED)
find_package(Freetype REQUIRED)  # the report's labels (dispatcher/core/labels.h)
find_package(OpenEXR REQUIRED)
add_library(dispatcher_base STATIC dispatcher/core/core.cpp dispatcher/core/memory.cpp
  dispatcher/core/image_read.cpp dispatcher/core/oiio_module.cpp)
target_include_directories(dispatcher_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dispatcher_base PUBLIC fmt::fmt Threads::Threads PNG::PNG OpenEXR::OpenEXR
  ${CMAKE_DL_LIBS})
target_compile_definitions(dispatcher_base PRIVATE
  DISPATCHER_OIIO_MODULE_INSTALLED="${CMAKE_INSTALL_FULL_LIBDIR}/dispatcher/dispatcher_oiio.so")

# The built-in engine traces large meshes with Embree (adapters/builtin/geometry/embree_triangles.h).
find_package(embree 3 REQUIRED)
add_subdirectory(adapters)
add_subdirectory(dispatcher)

# The tracing benchmark compares the built-in engine's tracing with Embree's on the same rays
# (scripts/bench-tracer).
add_executable(bench_tracer tests/bench/bench_tracer.cpp)
target_link_libraries(bench_tracer PRIVATE dispatcher_builtin embree)

if(DISPATCHER_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

include(CTest)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# scripts/bench-master: the master's cost per event at 10 to 10^4 simulated ranks.
add_executable(bench_master EXCLUDE_FROM_ALL tests/bench/bench_master.cpp)
target_link_libraries(bench_master PRIVATE dispatcher_core)
dispatcher_link_oiio(bench_master)
# ... and under mpirun, with an engine that does nothing: buckets per second.
add_executable(bench_master_mpi EXCLUDE_FROM_ALL tests/bench/bench_master_mpi.cpp)
target_link_libraries(bench_master_mpi PRIVATE dispatcher_core)
dispatcher_link_oiio(bench_master_mpi)

# scripts/bench-photons: the caustic map built on every rank against broadcast from the master
# (a benchmark, not part of the engine, which knows nothing of MPI).
add_executable(bench_photon_map EXCLUDE_FROM_ALL tests/bench/bench_photon_map.cpp)
target_link_libraries(bench_photon_map PRIVATE dispatcher_builtin MPI::MPI_CXX)
