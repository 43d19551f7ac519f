trolley_test(test_absolute_model SOURCES test_absolute_model.cpp DEPS trolley::estimation)
