trolley_test(test_models SOURCES test_models.cpp DEPS trolley::models)
