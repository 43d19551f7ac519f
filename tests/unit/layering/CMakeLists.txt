# The include layering (tools/check-layering.sh): the tree itself passes, and each rule fires on a
# hand-made tree that breaks it, naming file:line and the rule.
add_test(NAME layering.tree COMMAND ${PROJECT_SOURCE_DIR}/tools/check-layering.sh ${PROJECT_SOURCE_DIR})
add_test(NAME layering.rules
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_rules.sh ${PROJECT_SOURCE_DIR}/tools/check-layering.sh)
set_tests_properties(layering.tree layering.rules PROPERTIES LABELS unit TIMEOUT 120)
