#pragma once
// The contract between trolleyd's core and every device driver (the chrony refclock idea: a
// tiny interface). A driver owns its transport, runs in its own thread, pushes records into the
// RecordSink it was given and keeps counters for status. Device errors never escape run():
// they are counted, reported as DeviceStatus records and recovered from (reopen with back-off).
#include <cstdint>
#include <stop_token>
#include <string>

#include "daq/log/sink.hpp"
#include "timing/time.hpp"

namespace trolley::drivers {

/// A snapshot of a driver's health for `trolleyctl status`.
struct DriverStatus {
  std::string state = "starting";   ///< "connected", "disconnected", "error", ...
  uint64_t records = 0;             ///< records pushed
  uint64_t bytes = 0;               ///< raw bytes received (stream drivers)
  uint64_t errors = 0;              ///< device errors (timeouts, exceptions, read errors)
  uint64_t decode_errors = 0;       ///< bad checksums, malformed frames, garbage
  uint64_t reconnects = 0;
  HostTime last_record;             ///< host time of the last record pushed (0 = none yet)
  std::string last_error;           ///< text of the most recent error, empty if none
};

class Driver {
 public:
  virtual ~Driver() = default;
  /// Runs until `stop` is requested; returns promptly (within ~100 ms) after that. Never throws
  /// on device errors.
  virtual void run(std::stop_token stop) = 0;
  /// Thread-safe snapshot; may be called from any thread at any time.
  virtual DriverStatus status() const = 0;
};

}  // namespace trolley::drivers
