# One libFuzzer binary per harness, built with -DDISPATCHER_FUZZ=ON into build-fuzz/ by
# `scripts/fuzz --build` (target `fuzz`); `scripts/fuzz SECONDS` runs them.
add_custom_target(fuzz)
foreach(harness sdl job wire journal)
  add_executable(fuzz_${harness} ${harness}_fuzz.cpp)
  target_link_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${harness} PRIVATE DISPATCHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(fuzz fuzz_${harness})
endforeach()
target_link_libraries(fuzz_sdl PRIVATE dispatcher_builtin)
target_link_libraries(fuzz_job PRIVATE dispatcher_core)
target_link_libraries(fuzz_wire PRIVATE dispatcher_core)
target_link_libraries(fuzz_journal PRIVATE dispatcher_core)
# The seeds of the wire and journal harnesses (encoded messages, a real journal).
add_executable(fuzz_seeds seeds.cpp)
target_link_libraries(fuzz_seeds PRIVATE dispatcher_core)
add_dependencies(fuzz fuzz_seeds)
