trolley_test(test_io_serial_tcp SOURCES test_serial_tcp.cpp DEPS trolley::io TIMEOUT 60)
trolley_test(test_io_modbus SOURCES test_modbus.cpp DEPS trolley::io TIMEOUT 60)
trolley_test(test_io_iio SOURCES test_iio.cpp DEPS trolley::io TIMEOUT 30)
trolley_test(test_io_counter_gpio SOURCES test_counter_gpio.cpp DEPS trolley::io TIMEOUT 30)
