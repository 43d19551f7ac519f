# trolley::odometer — wheel encoders over Modbus (ADAM-6051 style), counter chardev or GPIO. See README.md.
trolley_library(odometer
  SOURCES odometer.cpp kind.cpp
  DEPS trolley::io trolley::log)
