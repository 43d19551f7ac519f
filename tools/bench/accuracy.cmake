# accuracy: simulate, process, compare with the simulator's truth (issue 7). Not a test.
# Run: build/tools/bench/accuracy [SCENARIO ...]   (default: short-gps and fwd-bwd-gps)
add_executable(accuracy ${CMAKE_CURRENT_LIST_DIR}/accuracy.cpp)
target_link_libraries(accuracy PRIVATE trolley::products)
target_compile_definitions(accuracy PRIVATE
  TROLLEY_SIM_BIN="$<TARGET_FILE:trolley-sim>" TROLLEY_PROCESS_BIN="$<TARGET_FILE:trolley-process>"
  TROLLEY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(accuracy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools/bench)
add_dependencies(accuracy trolley-sim trolley-process)
trolley_warnings(accuracy)
