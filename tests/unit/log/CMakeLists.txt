trolley_test(test_records SOURCES test_records.cpp DEPS trolley::log)
