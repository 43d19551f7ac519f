# trolley::daq — the core of trolleyd: configuration, journal, runs, control socket, RT settings,
# sd_notify, driver registry and the daemon itself. trolleyd's main() is in daq/trolleyd/.
trolley_library(daq
  SOURCES config.cpp control.cpp journal.cpp system.cpp
  DEPS trolley::timing PkgConfig::TOMLPP nlohmann_json::nlohmann_json PkgConfig::SYSTEMD Threads::Threads)
