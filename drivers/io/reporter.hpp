#pragma once
// DeviceReporter: the bookkeeping every driver needs — a thread-safe DriverStatus, and the
// DeviceStatus records that make device trouble visible in the log. Policy:
//   * every error is counted (status().errors, DeviceStatus::error_count);
//   * a state change (connected, disconnected, first error after a good period) is always
//     recorded;
//   * while errors of one kind repeat (kind = the text before the first ':', e.g. "timeout"), at
//     most one Error record per `min_interval` (default 1 s) carries the running count and the
//     latest reason, so a dead 1 kHz device costs 1 record/s, not 1000; a new kind is recorded
//     at once;
//   * the first success after errors records a Connected "recovered" record.
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "daq/log/records.hpp"
#include "daq/log/sink.hpp"
#include "drivers/driver.hpp"
#include "drivers/io/backoff.hpp"

namespace trolley::io {

class DeviceReporter {
 public:
  explicit DeviceReporter(log::RecordSink& sink, Duration min_interval = Duration::from_s(1))
      : sink_(sink), min_interval_(min_interval) {}

  /// The device opened / connected. `text` e.g. describe().
  void connected(const std::string& text);
  /// The device went away (or an open attempt failed): counted, recorded (rate-limited only
  /// for repeated open failures).
  void disconnected(const std::string& text, bool open_failure = false);
  /// A failed poll / read / decode on an open device: counted, recorded (rate-limited).
  void error(const std::string& text, bool decode_error = false);
  /// A poll succeeded; records "recovered" if the previous poll had failed.
  void ok();
  /// Pushes a record through the sink and counts it.
  bool push(log::RecordType type, HostTime t, std::span<const std::byte> payload, uint32_t flags = log::kFlagNone);
  void add_bytes(uint64_t n);
  void set_state(const std::string& state);

  drivers::DriverStatus status() const;
  uint32_t error_count() const;

 private:
  void emit_locked(log::DeviceState state, const std::string& text);

  log::RecordSink& sink_;
  Duration min_interval_;
  mutable std::mutex mutex_;
  drivers::DriverStatus status_;
  bool failing_ = false;
  HostTime last_error_record_;
  bool have_error_record_ = false;
  std::string last_error_kind_;
  std::vector<std::byte> scratch_;
};

/// The usual mapping of a ReconnectingStream step onto the reporter, for stream drivers (NMEA,
/// GeoCOM, ...): Connected → connected(), Disconnected → disconnected(), OpenFailed →
/// disconnected(open_failure), Data → add_bytes() + ok(). Returns true for Data.
bool report_stream_event(const StreamEvent& ev, DeviceReporter& reporter);

}  // namespace trolley::io
