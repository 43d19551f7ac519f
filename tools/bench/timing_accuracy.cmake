# timing_accuracy: live vs offline clock-model accuracy on the synthetic PPS scenario (issue 4).
trolley_executable(timing_accuracy SOURCES ${CMAKE_CURRENT_LIST_DIR}/timing_accuracy.cpp DEPS trolley::timing NOINSTALL)
