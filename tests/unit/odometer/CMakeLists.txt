trolley_test(test_odometer SOURCES test_odometer.cpp DEPS trolley::odometer TIMEOUT 90)
trolley_test(test_odometer_alloc SOURCES test_odometer_alloc.cpp DEPS trolley::odometer TIMEOUT 60)
