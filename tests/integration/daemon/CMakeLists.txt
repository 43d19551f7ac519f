# trolleyd end to end: the daemon as a process (control, signals, recovery, disk full, systemd),
# and against the simulated trolley (trolley-sim devices, in process) when that is built.
trolley_test(test_daemon_process
  SOURCES test_daemon_process.cpp
  DEPS trolley::daq trolley::log
  TIMEOUT 120 LABELS integration)
if(TARGET test_daemon_process)
  add_dependencies(test_daemon_process trolleyd trolleyctl)
endif()
# Needs the device emulation (-DTROLLEY_SIM_DEVICES=ON builds trolley::simdevices).
if(TARGET trolley::simdevices)
  trolley_test(test_daemon_sim
    SOURCES test_daemon_sim.cpp
    DEPS trolley::daq trolley::log trolley::simdevices
    TIMEOUT 120 LABELS integration)
  if(TARGET test_daemon_sim)
    add_dependencies(test_daemon_sim trolleyd)
  endif()
endif()
