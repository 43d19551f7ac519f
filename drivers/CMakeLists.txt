# drivers/: io/ transports and one folder per sensor family (codec + driver). Each folder is its
# own module (trolley::io, trolley::nmea, trolley::adc, trolley::odometer, ...).
trolley_add_subdirs()
