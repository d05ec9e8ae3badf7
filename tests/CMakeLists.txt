# One GoogleTest binary for every *_test.cpp in the folders that mirror the source tree; end-to-end cases run the real mpirun.
include(GoogleTest)
if(DISPATCHER_MPI STREQUAL "mpich")
  # The MPICH build runs a handful of end-to-end tests only (scripts/test): the others do not
  # depend on the MPI library, and mpich_e2e.cpp compares with the Open MPI build's images.
  set(DISPATCHER_OPENMPI_BINARY "${PROJECT_SOURCE_DIR}/build/dispatcher/dispatcher" CACHE FILEPATH
      "the Open MPI build's dispatcher, for the MPICH build's comparison")
  set(e2e_sources e2e/render_e2e.cpp e2e/slurm_e2e.cpp e2e/mpich_e2e.cpp)
  set(e2e_filter "Render.ReportAndMapsSayWhoRenderedWhat:Mpich.*:Slurm.SrunWithPmi*:Slurm.PlainSrunIsRefusedWithAdvice")
  set(e2e_labels e2e mpich)
else()
  file(GLOB_RECURSE unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  add_executable(unit_tests ${unit_sources})
  target_link_libraries(unit_tests PRIVATE dispatcher_core dispatcher_adapters GTest::gtest_main)
  dispatcher_link_oiio(unit_tests)
  target_compile_definitions(unit_tests PRIVATE
    DISPATCHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60)
  # The fuzzers' smoke pass: every harness of tests/fuzz for 15 s (scripts/setup builds them).
  add_test(NAME fuzz_smoke COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz 15)
  set_tests_properties(fuzz_smoke PROPERTIES LABELS fuzz TIMEOUT 600)
  file(GLOB e2e_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/*_e2e.cpp)
  list(FILTER e2e_sources EXCLUDE REGEX "mpich_e2e")
  set(e2e_filter "*")
  set(e2e_labels e2e)
endif()

# End-to-end: the real binary, alone and under mpirun (mpiexec.mpich in the MPICH build).
add_executable(e2e_tests ${e2e_sources})
target_link_libraries(e2e_tests PRIVATE dispatcher_core GTest::gtest_main)
dispatcher_link_oiio(e2e_tests)
target_compile_definitions(e2e_tests PRIVATE
  DISPATCHER_BINARY="$<TARGET_FILE:dispatcher>" DISPATCHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(DISPATCHER_MPI STREQUAL "mpich")
  target_compile_definitions(e2e_tests PRIVATE E2E_MPICH=1 E2E_MPIEXEC="${MPIEXEC_EXECUTABLE}"
    DISPATCHER_OPENMPI_BINARY="${DISPATCHER_OPENMPI_BINARY}")
endif()
add_dependencies(e2e_tests dispatcher)
# Seconds per end-to-end test; the sanitizer build (scripts/sanitize) runs several times slower.
set(DISPATCHER_E2E_TIMEOUT 300 CACHE STRING "seconds before an end-to-end test is stopped")
gtest_discover_tests(e2e_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "${e2e_filter}"
  PROPERTIES TIMEOUT ${DISPATCHER_E2E_TIMEOUT} LABELS "${e2e_labels}")
