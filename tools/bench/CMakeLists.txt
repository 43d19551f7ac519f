# tools/bench: benchmarks (not tests). Each benchmark is its own .cmake fragment here.
if(NOT TROLLEY_BUILD_BENCH)
  return()
endif()
file(GLOB _bench_fragments ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
list(SORT _bench_fragments)
foreach(_f IN LISTS _bench_fragments)
  include(${_f})
endforeach()
