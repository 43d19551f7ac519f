# trolley-sim log -> trolley-process: products, passes, errors and exit codes.
trolley_test(test_process_e2e SOURCES test_process_e2e.cpp DEPS trolley::products nlohmann_json::nlohmann_json
  TIMEOUT 900 LABELS integration)  # each test re-simulates and re-processes: minutes under ASan
add_dependencies(test_process_e2e trolley-sim trolley-process)
