# trolley::io — transports: serial, TCP, Modbus (libmodbus), counter chardev, GPIO (libgpiod 1.6),
# IIO buffers, reconnect back-off. Codecs elsewhere bind to stream.hpp.
trolley_library(io
  SOURCES backoff.cpp fd_read.cpp reporter.cpp serial.cpp tcp.cpp modbus.cpp counter.cpp gpio.cpp iio.cpp settings.cpp
  DEPS trolley::timing trolley::log trolley::config_reader PkgConfig::MODBUS PkgConfig::GPIOD Threads::Threads)
