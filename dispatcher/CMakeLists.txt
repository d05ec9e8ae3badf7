# The MPI program: core (shared vocabulary), run (job, buckets, schedule, master, worker, film,
# report), mpi (the only code that speaks MPI), compare (engine comparison).
add_library(dispatcher_core STATIC
  core/labels.cpp core/html.cpp
  run/job.cpp run/partition.cpp run/schedule.cpp run/costs.cpp run/film.cpp run/display.cpp run/report.cpp run/report_charts.cpp run/scene_defaults.cpp run/progress.cpp
  run/wire.cpp run/journal.cpp run/local_link.cpp run/worker.cpp run/frame_assembler.cpp run/master.cpp
  run/render_run.cpp run/staging.cpp run/report_page.cpp run/live_view.cpp run/live_server.cpp run/live_page.cpp
  mpi/communicator.cpp mpi/launch_check.cpp
  simulate/simulated_link.cpp simulate/simulate.cpp simulate/advise.cpp
  compare/metrics.cpp compare/compare_plan.cpp compare/compare.cpp
  compare/compare_report.cpp compare/compare_plot.cpp)
target_include_directories(dispatcher_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dispatcher_core PUBLIC
  dispatcher_base dispatcher_adapters MPI::MPI_CXX OpenImageIO::OpenImageIO tomlplusplus::tomlplusplus
  nlohmann_json::nlohmann_json Threads::Threads PkgConfig::HTTPLIB)

add_executable(dispatcher main.cpp)
target_link_libraries(dispatcher PRIVATE dispatcher_core CLI11::CLI11)
install(TARGETS dispatcher RUNTIME DESTINATION bin)
