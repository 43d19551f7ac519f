#pragma once
// The one interface through which every producer (driver, PPS source, clock model, daemon)
// hands records to the core. The core decides policy: it assigns the source id and sequence
// number, adds the GPS time from the live clock model, and puts the record into that producer's
// ring. Producers never block on it and never know where records go.
#include <cstdint>
#include <span>

#include "daq/log/records.hpp"

namespace trolley::log {

class RecordSink {
 public:
  virtual ~RecordSink() = default;
  /// Hands over one record; `host_time` is the acquisition time (see records.hpp for what it
  /// means per type). Never blocks, never throws. Returns false when the record was dropped
  /// (full ring); the sink counts the loss and writes a Gap record itself, the producer need not.
  virtual bool push(RecordType type, HostTime host_time, std::span<const std::byte> payload,
                    uint32_t flags = kFlagNone) = 0;
};

}  // namespace trolley::log
