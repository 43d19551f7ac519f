# trolley::calibration — parse and write calibration.toml (config/calibration.example.toml).
trolley_library(calibration SOURCES calibration.cpp schema.cpp DEPS trolley::config_reader trolley::numeric)
