file(GLOB _sim_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
trolley_test(test_sim SOURCES ${_sim_tests} DEPS trolley::sim TIMEOUT 300 LABELS unit)
