trolley_test(test_odometer SOURCES test_odometer.cpp DEPS trolley::odometer TIMEOUT 90)
