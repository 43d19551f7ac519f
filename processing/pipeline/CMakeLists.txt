# trolley::pipeline — trolley-process stages glued together: load/decode, re-time, reconstruct,
# sensor models, GPS, synchronisation, filter/smoother, products.
trolley_library(pipeline
  SOURCES load.cpp
  DEPS trolley::log trolley::nmea trolley::timing trolley::calibration trolley::products)
