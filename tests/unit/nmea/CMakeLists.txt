trolley_test(test_nmea_gpsd SOURCES test_gpsd.cpp DEPS trolley::nmea nlohmann_json::nlohmann_json TIMEOUT 120)
