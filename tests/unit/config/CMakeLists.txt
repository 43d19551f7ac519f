trolley_test(test_config_reader SOURCES test_reader.cpp DEPS trolley::config_reader)
