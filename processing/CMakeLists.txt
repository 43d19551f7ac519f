# processing/: trolley-process stages; processing/geometry holds alignment elements and clothoids.
trolley_add_subdirs()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/processing.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/processing.cmake)
endif()
