# Engine "povray": POV-Ray 3.7 per bucket, in a sandbox.
add_library(dispatcher_povray STATIC povray_engine.cpp povray_options.cpp scene_scan.cpp)
target_include_directories(dispatcher_povray PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dispatcher_povray PUBLIC dispatcher_process dispatcher_builtin)
