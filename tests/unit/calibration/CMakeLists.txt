trolley_test(test_calibration SOURCES test_calibration.cpp DEPS trolley::calibration)
