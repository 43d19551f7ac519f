# systemd/: unit, sysusers.d and tmpfiles.d entries (see issue 6).
# The unit in the source tree names /usr/bin and /etc/trolley (a package built with
# -DCMAKE_INSTALL_PREFIX=/usr); the installed copy names this build's directories instead, so a
# default /usr/local install starts the binary it installed.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/trolleyd.service _unit)
string(REPLACE "/usr/bin/" "${CMAKE_INSTALL_FULL_BINDIR}/" _unit "${_unit}")
string(REPLACE "/etc/trolley/" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/trolley/" _unit "${_unit}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/trolleyd.service "${_unit}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/trolleyd.service)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/trolleyd.service DESTINATION lib/systemd/system)
install(FILES trolley-sysusers.conf DESTINATION lib/sysusers.d RENAME trolley.conf)
install(FILES trolley-tmpfiles.conf DESTINATION lib/tmpfiles.d RENAME trolley.conf)
