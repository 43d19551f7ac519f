# trolley::pipeline — trolley-process stages glued together: load/decode, re-time, reconstruct,
# sensor models, GPS, synchronisation, filter/smoother, products.
trolley_library(pipeline
  SOURCES load.cpp config.cpp process.cpp retime.cpp
  DEPS trolley::log trolley::nmea_codec trolley::timing trolley::calibration trolley::products trolley::filters trolley::models trolley::estimation)
