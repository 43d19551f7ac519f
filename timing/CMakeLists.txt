# trolley::timing — time types, clock domains, leap seconds, PPS sources, pairing, clock model,
# offline re-timing. Depends on nothing else in the project.
trolley_library(timing
  SOURCES clock.cpp utc.cpp pps.cpp pps_socket.cpp pps_kernel.cpp pps_gpio.cpp pairing.cpp line_fit.cpp clock_model.cpp synthetic.cpp offline.cpp
  DEPS Threads::Threads PkgConfig::GPIOD)
