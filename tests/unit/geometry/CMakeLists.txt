trolley_test(test_geometry SOURCES test_alignment.cpp DEPS trolley::geometry LABELS unit)
