# trolleyd, the acquisition service (daq/core holds everything but main()).
trolley_executable(trolleyd SOURCES main.cpp DEPS trolley::daq trolley::kinds trolley::cli)
