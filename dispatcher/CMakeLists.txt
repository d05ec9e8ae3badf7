# The MPI program: job, buckets, scheduling, master, worker, film, report.
add_library(dispatcher_core STATIC
  job.cpp partition.cpp schedule.cpp film.cpp report.cpp progress.cpp
  mpi_link.cpp local_link.cpp worker.cpp master.cpp)
target_include_directories(dispatcher_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dispatcher_core PUBLIC
  dispatcher_adapters MPI::MPI_CXX OpenImageIO::OpenImageIO tomlplusplus::tomlplusplus
  nlohmann_json::nlohmann_json Threads::Threads)

add_executable(dispatcher main.cpp)
target_link_libraries(dispatcher PRIVATE dispatcher_core CLI11::CLI11)
install(TARGETS dispatcher RUNTIME DESTINATION bin)
