# tools/bench/log_throughput: SPSC ring and segment writer throughput (see the source header).
trolley_executable(log_throughput SOURCES ${CMAKE_CURRENT_LIST_DIR}/log_throughput.cpp DEPS trolley::log Threads::Threads NOINSTALL)
