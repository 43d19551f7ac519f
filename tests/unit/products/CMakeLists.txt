trolley_test(test_products SOURCES test_products.cpp DEPS trolley::products TIMEOUT 120)
