# The MPI program: job, buckets, scheduling, master, worker, film, report; and compare.
add_library(dispatcher_core STATIC
  job.cpp partition.cpp schedule.cpp film.cpp report.cpp progress.cpp
  mpi_link.cpp local_link.cpp worker.cpp master.cpp render_run.cpp shared_resource.cpp
  pixel_font.cpp metrics.cpp blend_export.cpp compare_plan.cpp compare.cpp compare_report.cpp
  compare_plot.cpp)
target_include_directories(dispatcher_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dispatcher_core PUBLIC
  dispatcher_adapters MPI::MPI_CXX OpenImageIO::OpenImageIO tomlplusplus::tomlplusplus
  nlohmann_json::nlohmann_json Threads::Threads)
include(GNUInstallDirs)
# Where compare looks for the .blend export script: beside the installed binary first, then
# the source tree (a build that is run in place).
target_compile_definitions(dispatcher_core PRIVATE
  DISPATCHER_EXPORT_SCRIPT_SOURCE="${CMAKE_CURRENT_SOURCE_DIR}/blend_to_pov.py"
  DISPATCHER_EXPORT_SCRIPT_INSTALLED="${CMAKE_INSTALL_FULL_DATADIR}/dispatcher/blend_to_pov.py")

add_executable(dispatcher main.cpp)
target_link_libraries(dispatcher PRIVATE dispatcher_core CLI11::CLI11)
install(TARGETS dispatcher RUNTIME DESTINATION bin)
install(FILES blend_to_pov.py DESTINATION ${CMAKE_INSTALL_DATADIR}/dispatcher)
