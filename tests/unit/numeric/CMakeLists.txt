trolley_test(test_numeric SOURCES test_numeric.cpp DEPS trolley::numeric trolley::filters)
