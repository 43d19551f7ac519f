# daq/: trolleyd (configuration, driver registry, threads, runs, control socket, sd_notify).
# daq/log is added from the top level before drivers (drivers depend on it); it is skipped here.
trolley_add_subdirs(log)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/daq.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/daq.cmake)
endif()
