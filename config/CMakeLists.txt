# config/: annotated example configurations, installed as documentation/examples.
file(GLOB _examples ${CMAKE_CURRENT_SOURCE_DIR}/*.toml)
install(FILES ${_examples} DESTINATION ${CMAKE_INSTALL_DATADIR}/trolley/config)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/scenarios DESTINATION ${CMAKE_INSTALL_DATADIR}/trolley/config)
