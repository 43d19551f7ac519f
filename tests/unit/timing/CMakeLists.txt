trolley_test(test_timing_utc SOURCES test_utc.cpp DEPS trolley::timing)
trolley_test(test_timing_pps_sources SOURCES test_pps_sources.cpp DEPS trolley::timing)
trolley_test(test_timing_pairing SOURCES test_pairing.cpp DEPS trolley::timing)
trolley_test(test_timing_clock_model SOURCES test_clock_model.cpp DEPS trolley::timing)
