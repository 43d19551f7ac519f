trolley_test(test_timing_utc SOURCES test_utc.cpp DEPS trolley::timing)
