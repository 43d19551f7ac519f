# process_throughput: filter + smoother epochs/s on one core, and wall time / peak memory of
# trolley-process on long-gps.toml (issue 7). Not a test.
# Run: build/tools/bench/process_throughput [--skip-run]
add_executable(process_throughput ${CMAKE_CURRENT_LIST_DIR}/process_throughput.cpp)
target_link_libraries(process_throughput PRIVATE trolley::estimation)
target_compile_definitions(process_throughput PRIVATE
  TROLLEY_SIM_BIN="$<TARGET_FILE:trolley-sim>" TROLLEY_PROCESS_BIN="$<TARGET_FILE:trolley-process>"
  TROLLEY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(process_throughput PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools/bench)
add_dependencies(process_throughput trolley-sim trolley-process)
trolley_warnings(process_throughput)
