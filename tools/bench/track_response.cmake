# track_response: transfer function of cant, gauge, twist, gradient and curvature over
# wavelength, speed and direction, plus a 3 m twist fault (issue 13). Not a test.
# Run: build/tools/bench/track_response [--speeds 0.5,1.2,2.0] [--wavelengths 2,3,5,9,15,25,50]
add_executable(track_response ${CMAKE_CURRENT_LIST_DIR}/track_response.cpp)
target_link_libraries(track_response PRIVATE trolley::products Threads::Threads)
target_compile_definitions(track_response PRIVATE
  TROLLEY_SIM_BIN="$<TARGET_FILE:trolley-sim>" TROLLEY_PROCESS_BIN="$<TARGET_FILE:trolley-process>")
set_target_properties(track_response PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools/bench)
add_dependencies(track_response trolley-sim trolley-process)
trolley_warnings(track_response)
