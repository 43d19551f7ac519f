# trolley::kinds — the registration list of sensor kinds (kinds.cpp, one line per kind) and what
# is shared by all kinds (common keys, health, --list-kinds text). Every family folder with a
# kind.cpp is linked in, so a new family touches only its folder and one registration line.
file(GLOB _kind_sources RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/.. ${CMAKE_CURRENT_SOURCE_DIR}/../*/kind.cpp)
set(_families)
foreach(_src IN LISTS _kind_sources)
  get_filename_component(_family ${_src} DIRECTORY)
  list(APPEND _families trolley::${_family})
endforeach()
trolley_library(kinds
  SOURCES kinds.cpp describe.cpp
  DEPS trolley::config_reader trolley::log ${_families})
