# config/: annotated example configurations, installed as documentation/examples.
file(GLOB _examples ${CMAKE_CURRENT_SOURCE_DIR}/*.toml)
install(FILES ${_examples} DESTINATION ${CMAKE_INSTALL_DATADIR}/trolley/config)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/scenarios DESTINATION ${CMAKE_INSTALL_DATADIR}/trolley/config)
# The daemon's configuration where the unit looks for it (<sysconfdir>/trolley/trolleyd.toml),
# from the annotated example -- only when there is none yet: a reinstall never overwrites the
# operator's file. The folder is the configured CMAKE_INSTALL_FULL_SYSCONFDIR, the one the unit
# names (systemd/CMakeLists.txt); only when the prefix is changed at install time (cmake
# --install --prefix P) it is P/etc -- the unit then still names the configured folders.
install(CODE "
  if(\"\${CMAKE_INSTALL_PREFIX}\" STREQUAL \"${CMAKE_INSTALL_PREFIX}\")
    set(_etc \"${CMAKE_INSTALL_FULL_SYSCONFDIR}\")
  else()
    set(_etc \"\${CMAKE_INSTALL_PREFIX}/etc\")
  endif()
  set(_dst \"\$ENV{DESTDIR}\${_etc}/trolley/trolleyd.toml\")
  if(NOT EXISTS \"\${_dst}\")
    message(STATUS \"Installing: \${_dst}\")
    file(MAKE_DIRECTORY \"\$ENV{DESTDIR}\${_etc}/trolley\")
    file(COPY_FILE \"${CMAKE_CURRENT_SOURCE_DIR}/trolleyd.example.toml\" \"\${_dst}\")
  else()
    message(STATUS \"Kept: \${_dst} (exists)\")
  endif()
")
