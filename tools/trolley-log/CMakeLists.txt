# trolley-log: inspect, verify and export runs. Every cmd_*.cpp here is one subcommand.
file(GLOB _cmds CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
file(GLOB _extra CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
set(TROLLEY_LOG_DEPS trolley::log trolley::timing trolley::kinds trolley::cli nlohmann_json::nlohmann_json)
foreach(_f IN LISTS _extra)
  include(${_f})   # cmd owners add their libraries to TROLLEY_LOG_DEPS (e.g. nmea.cmake)
endforeach()
trolley_executable(trolley-log SOURCES main.cpp ${_cmds} DEPS ${TROLLEY_LOG_DEPS})
