# daemon_load: trolleyd CPU at nominal load and the highest zero-loss raw-byte rate. Needs the
# device emulation (-DTROLLEY_SIM_DEVICES=ON); tools/trolley-sim is configured after tools/bench,
# so the target is defined at the end of the top-level directory.
# Run: TROLLEY_BUILD_DIR=build build/tools/bench/daemon_load [--seconds 60]
function(trolley_daemon_load_bench)
  set(src_dir ${PROJECT_SOURCE_DIR}/tools/bench)
  if(TARGET trolley::simdevices AND TARGET trolley::daq)
    add_executable(daemon_load ${src_dir}/daemon_load.cpp)
    target_link_libraries(daemon_load PRIVATE trolley::daq trolley::log trolley::simdevices)
    set_target_properties(daemon_load PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools/bench)
    trolley_warnings(daemon_load)
    add_dependencies(daemon_load trolleyd)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL trolley_daemon_load_bench)
