# trolley-process with [gps.geoid]: control points along chainage, a GeographicLib grid, errors.
trolley_test(test_geoid_e2e SOURCES test_geoid_e2e.cpp DEPS trolley::products nlohmann_json::nlohmann_json
  TIMEOUT 900 LABELS integration)  # re-processes a short run four times: minutes under ASan
add_dependencies(test_geoid_e2e trolley-sim trolley-process)
