list(APPEND TROLLEY_LOG_DEPS trolley::nmea_codec)
