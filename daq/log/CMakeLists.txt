# trolley::log — record format, SPSC rings, segment writer and reader. Shared by daq, processing
# and tools. Depends on trolley::timing only.
trolley_library(log
  SOURCES records.cpp segment.cpp ring_sink.cpp manifest.cpp writer.cpp reader.cpp recorder.cpp
    record_json.cpp summary.cpp
  DEPS trolley::timing nlohmann_json::nlohmann_json Threads::Threads)
