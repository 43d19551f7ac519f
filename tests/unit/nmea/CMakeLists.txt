trolley_test(test_nmea_gpsd SOURCES test_gpsd.cpp DEPS trolley::nmea nlohmann_json::nlohmann_json TIMEOUT 120)
trolley_test(test_nmea_framer SOURCES test_framer.cpp DEPS trolley::nmea TIMEOUT 120)
trolley_test(test_nmea_sentences SOURCES test_sentences.cpp DEPS trolley::nmea TIMEOUT 60)
