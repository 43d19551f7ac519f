trolley_test(test_records SOURCES test_records.cpp DEPS trolley::log)
trolley_test(test_log_ring SOURCES test_ring.cpp DEPS trolley::log)
trolley_test(test_log_writer_reader SOURCES test_writer_reader.cpp DEPS trolley::log)
