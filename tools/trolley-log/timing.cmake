# trolley-log timing (cmd_timing.cpp): offline re-timing report; needs the timing library.
list(APPEND TROLLEY_LOG_DEPS trolley::timing)
