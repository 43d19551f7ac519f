# systemd/: unit, its instrument-network drop-in, sysusers.d and tmpfiles.d entries.
# The unit in the source tree names /usr/bin and /etc/trolley (a package built with
# -DCMAKE_INSTALL_PREFIX=/usr); the installed copy names this build's directories instead, so a
# default /usr/local install starts the binary it installed.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/trolleyd.service _unit)
string(REPLACE "/usr/bin/" "${CMAKE_INSTALL_FULL_BINDIR}/" _unit "${_unit}")
string(REPLACE "/etc/trolley/" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/trolley/" _unit "${_unit}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/trolleyd.service "${_unit}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/trolleyd.service)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/trolleyd.service DESTINATION lib/systemd/system)
# The instrument network (IPAddressAllow=) as a vendor drop-in an operator replaces from /etc;
# copied beside the generated unit too, so that tests read the unit as it is installed.
configure_file(trolleyd.service.d/instrument-network.conf
  ${CMAKE_CURRENT_BINARY_DIR}/trolleyd.service.d/instrument-network.conf COPYONLY)
install(FILES trolleyd.service.d/instrument-network.conf DESTINATION lib/systemd/system/trolleyd.service.d)
install(FILES trolley-sysusers.conf DESTINATION lib/sysusers.d RENAME trolley.conf)
install(FILES trolley-tmpfiles.conf DESTINATION lib/tmpfiles.d RENAME trolley.conf)
