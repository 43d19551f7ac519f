trolley_test(test_adc SOURCES test_adc.cpp DEPS trolley::adc TIMEOUT 90)
