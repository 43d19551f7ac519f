# trolley-log timing (cmd_timing.cpp): offline re-timing report; needs the timing library and the
# NMEA codec (to re-decode time messages from raw NMEA when a log has no time-message records).
list(APPEND TROLLEY_LOG_DEPS trolley::timing trolley::nmea_codec)
