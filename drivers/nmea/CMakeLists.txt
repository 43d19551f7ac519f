# NMEA 0183 receivers.
#   trolley::nmea_codec — pure codec: framing, sentence decoders, epoch assembly (no Linux headers,
#                         no transport); what processing and tools need.
#   trolley::nmea       — the codec plus NmeaDriver (binds an io::ByteStream, pushes records).
trolley_library(nmea_codec
  SOURCES framer.cpp sentences.cpp epoch.cpp
  DEPS trolley::timing trolley::log)
trolley_library(nmea
  SOURCES nmea_driver.cpp kind.cpp
  DEPS trolley::nmea_codec trolley::io)
trolley_fuzzer(nmea SOURCES fuzz_nmea.cpp DEPS trolley::nmea_codec)
