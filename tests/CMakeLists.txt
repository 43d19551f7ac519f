# tests/: unit/<module>/ per module, integration/ (sim <-> daemon <-> processor), data/ fixtures.
if(NOT TROLLEY_BUILD_TESTS)
  return()
endif()
add_subdirectory(unit)
add_subdirectory(integration)
