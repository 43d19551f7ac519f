trolley_test(test_filters SOURCES test_filters.cpp DEPS trolley::filters)
