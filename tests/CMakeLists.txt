# One GoogleTest binary for every *_test.cpp here; end-to-end cases run the real mpirun.
file(GLOB unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(unit_tests ${unit_sources})
target_link_libraries(unit_tests PRIVATE dispatcher_core dispatcher_adapters GTest::gtest_main)
target_compile_definitions(unit_tests PRIVATE
  DISPATCHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
include(GoogleTest)
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60)
