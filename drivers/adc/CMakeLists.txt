# trolley::adc — analogue channels over Modbus (ADAM-6017 style) or IIO. See README.md.
trolley_library(adc
  SOURCES adc.cpp kind.cpp
  DEPS trolley::io trolley::log)
