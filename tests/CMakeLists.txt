# One GoogleTest binary for every *_test.cpp in the folders that mirror the source tree; end-to-end cases run the real mpirun.
file(GLOB_RECURSE unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(unit_tests ${unit_sources})
target_link_libraries(unit_tests PRIVATE dispatcher_core dispatcher_adapters GTest::gtest_main)
target_compile_definitions(unit_tests PRIVATE
  DISPATCHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
include(GoogleTest)
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60)

# End-to-end: the real binary, alone and under mpirun.
file(GLOB e2e_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/*_e2e.cpp)
add_executable(e2e_tests ${e2e_sources})
target_link_libraries(e2e_tests PRIVATE dispatcher_core GTest::gtest_main)
target_compile_definitions(e2e_tests PRIVATE
  DISPATCHER_BINARY="$<TARGET_FILE:dispatcher>" DISPATCHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(e2e_tests dispatcher)
gtest_discover_tests(e2e_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS e2e)
