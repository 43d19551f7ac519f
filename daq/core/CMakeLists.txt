# trolley::daq — the core of trolleyd: configuration, journal, runs, control socket, RT settings,
# sd_notify, driver registry, timing service and the daemon itself. main() is in daq/trolleyd/.
trolley_library(daq
  SOURCES config.cpp control.cpp daemon.cpp journal.cpp registry.cpp runs.cpp system.cpp timing_service.cpp
  DEPS trolley::log trolley::timing PkgConfig::TOMLPP nlohmann_json::nlohmann_json PkgConfig::SYSTEMD
       Threads::Threads)
# Driver modules are wired into the registry when they are part of the build.
foreach(_drv nmea adc odometer io)
  if(TARGET trolley::${_drv})
    string(TOUPPER ${_drv} _DRV)
    target_link_libraries(trolley_daq PUBLIC trolley::${_drv})
    target_compile_definitions(trolley_daq PRIVATE TROLLEY_HAVE_${_DRV}=1)
  endif()
endforeach()
