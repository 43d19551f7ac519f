trolley_test(test_products SOURCES test_products.cpp DEPS trolley::products TIMEOUT 120)
trolley_test(test_wave_fit SOURCES test_wave_fit.cpp DEPS trolley::products TIMEOUT 60)
