# trolley::kinds — what is shared by all sensor kinds (look-up, common keys, health, the
# --list-kinds text) over the registration list drivers/registry.hpp. Every family folder with a
# kind.cpp is linked in, so a new family touches only its folder and one registration line.
file(GLOB _kind_sources RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/.. ${CMAKE_CURRENT_SOURCE_DIR}/../*/kind.cpp)
set(_families)
foreach(_src IN LISTS _kind_sources)
  get_filename_component(_family ${_src} DIRECTORY)
  list(APPEND _families trolley::${_family})
endforeach()
trolley_library(kinds
  SOURCES describe.cpp
  DEPS trolley::config_reader trolley::log ${_families})
