# trolley::nmea — NMEA 0183 framing and decoders (pure codec) and the NMEA stream driver.
trolley_library(nmea
  SOURCES framer.cpp sentences.cpp
  DEPS trolley::timing trolley::log)
