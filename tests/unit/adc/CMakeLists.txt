trolley_test(test_adc SOURCES test_adc.cpp DEPS trolley::adc TIMEOUT 90)
trolley_test(test_adc_alloc SOURCES test_adc_alloc.cpp DEPS trolley::adc TIMEOUT 60)
