# trolley::config_reader — the one strict TOML reader (file:line:col: key: reason, all errors at
# once, unknown keys rejected, keys declared with type, unit, default and documentation).
# Depends on toml++ and the standard library only, so every layer may use it.
trolley_library(config_reader
  SOURCES reader.cpp
  DEPS PkgConfig::TOMLPP)
