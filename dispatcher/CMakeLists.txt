# The MPI program: core (shared vocabulary), run (job, buckets, schedule, master, worker, film,
# report), mpi (the only code that speaks MPI), compare (engine comparison), simulate.

# What every rank runs: the job, the partition, the schedule, the wire, the journal, the worker
# and the collective steps of a render; and rank 0's master, its films and PNG frames, and the
# report (labels drawn with FreeType). No OpenImageIO here (core/oiio_module.h says why).
add_library(dispatcher_core STATIC
  run/job.cpp run/partition.cpp run/schedule.cpp run/costs.cpp run/scene_defaults.cpp
  run/wire.cpp run/journal.cpp run/local_link.cpp run/worker.cpp run/render_run.cpp
  run/staging.cpp run/rank_zero.cpp run/master.cpp run/frame_assembler.cpp run/film.cpp
  run/progress.cpp run/live_view.cpp run/report.cpp run/report_charts.cpp
  run/report_page.cpp core/labels.cpp core/html.cpp
  mpi/communicator.cpp mpi/launch_check.cpp compare/compare_plan.cpp)
target_include_directories(dispatcher_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dispatcher_core PUBLIC
  dispatcher_base dispatcher_adapters MPI::MPI_CXX tomlplusplus::tomlplusplus
  nlohmann_json::nlohmann_json Threads::Threads Freetype::Freetype)

# Everything built on OpenImageIO (run/rank_zero.h's OiioSide: other images than RGB PNG, colour
# management, the live page, compare, simulate): the
# OpenImageIO module, dispatcher_oiio.so beside the binary, which resolves the rest from the
# binary.
set(oiio_sources
  core/image_read_oiio.cpp run/oiio_side.cpp run/film_oiio.cpp run/display.cpp
  run/live_server.cpp run/live_page.cpp
  simulate/simulated_link.cpp simulate/simulate.cpp simulate/advise.cpp
  compare/metrics.cpp compare/compare.cpp
  compare/compare_report.cpp compare/compare_plot.cpp)
set(oiio_libraries OpenImageIO::OpenImageIO PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  tomlplusplus::tomlplusplus fmt::fmt MPI::MPI_CXX)
add_library(dispatcher_oiio_code OBJECT ${oiio_sources})
set_target_properties(dispatcher_oiio_code PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(dispatcher_oiio_code PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dispatcher_oiio_code PUBLIC ${oiio_libraries})

add_library(dispatcher_oiio MODULE $<TARGET_OBJECTS:dispatcher_oiio_code>)
set_target_properties(dispatcher_oiio PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY
  ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(dispatcher_oiio PRIVATE ${oiio_libraries})

# The same code linked into a program (the tests): the entry points are found in the program.
# Such a program links it whole and exports its symbols (dispatcher_link_oiio).
add_library(dispatcher_oiio_linked STATIC $<TARGET_OBJECTS:dispatcher_oiio_code>)
target_link_libraries(dispatcher_oiio_linked PUBLIC dispatcher_core ${oiio_libraries})
function(dispatcher_link_oiio target)
  target_link_libraries(${target} PRIVATE dispatcher_oiio_linked)
  set_target_properties(${target} PROPERTIES ENABLE_EXPORTS ON
    LINK_LIBRARY_OVERRIDE_dispatcher_oiio_linked WHOLE_ARCHIVE)
endfunction()

# The binary holds every rank's code and exports it whole, for the module to resolve against.
add_executable(dispatcher main.cpp)
target_link_libraries(dispatcher PRIVATE dispatcher_core CLI11::CLI11)
set_target_properties(dispatcher PROPERTIES ENABLE_EXPORTS ON)
foreach(lib dispatcher_core dispatcher_base dispatcher_adapters dispatcher_process
    dispatcher_builtin dispatcher_povray dispatcher_blender)
  set_property(TARGET dispatcher PROPERTY LINK_LIBRARY_OVERRIDE_${lib} WHOLE_ARCHIVE)
endforeach()
add_dependencies(dispatcher dispatcher_oiio)
install(TARGETS dispatcher RUNTIME DESTINATION bin)
install(TARGETS dispatcher_oiio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/dispatcher)
