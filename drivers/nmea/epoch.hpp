#pragma once
// From decoded sentences to what the log and the timing module want: the GPS second each sentence
// reports (TimeMessage) and one merged position per fix epoch (GpsFix).
//
// Pure logic (no Linux headers, no allocation), used by NmeaDriver; the daemon-free tests drive it
// directly.
//
// UTC -> GPS goes through timing/utc.hpp (leap-second table, GPS week-rollover guard):
//  - sentences with a date (RMC, ZDA, PJK, GGK) convert on their own;
//  - time-of-day-only sentences (GGA, GNS, GST) take the date nearest to the last GPS time
//    converted for this receiver once a dated sentence was seen (midnight crossings handled by
//    timing::gps_from_time_of_day, so a stream that stops sending dates keeps tracking), or, before
//    any dated sentence arrived, nearest to `reference` (the host's CLOCK_REALTIME by default:
//    right to within 12 h on any machine whose clock was ever set).
//
// Epochs: consecutive sentences with the same UTC time of day belong to one epoch (a receiver
// sends GGA, RMC, GST, ... of one measurement together). An epoch is complete when a sentence
// with another time of day arrives or when flush() is called (the driver does on a read timeout,
// i.e. the line went quiet after the burst, and on disconnect). Fields are merged the way gpsd
// merges them: a later sentence's present value replaces an earlier one; absent stays absent
// (NaN in GpsFix). An epoch without any sentence claiming a valid fix produces no GpsFix.
#include <cstdint>
#include <optional>

#include "daq/log/records.hpp"
#include "drivers/nmea/sentences.hpp"
#include "timing/time.hpp"

namespace trolley::nmea {

/// GGA-style quality code (GpsFix::quality: 0 invalid, 1 autonomous, 2 differential, 4 RTK
/// fixed, 5 RTK float) for a Trimble PTNL quality (trimble_quality_name()): RTK fix classes
/// (3, 7, 9, 12) -> 4; float classes and decimetre services (2, 6, 8, 10, 14, 15) -> 5;
/// differential (4, 5, 11, 13) -> 2; 1 -> 1; 0 and unknown -> 0.
uint8_t gga_quality_from_trimble(uint8_t trimble_quality);

/// GGA-style quality for an RMC / GNS mode indicator: R -> 4, F -> 5, D/P -> 2, A/E/M/S -> 1,
/// N -> 0 (E, M, S are not measurements; 1 keeps "valid" but the raw sentence says which).
uint8_t gga_quality_from_mode(char mode);

class EpochAssembler {
 public:
  struct Config {
    uint16_t gps_source = 0;  ///< TimeMessage::gps_source
    /// Reference for the week-rollover guard and for dating time-of-day-only sentences before a
    /// dated one arrived. nullopt: rollover guard uses the build date, dating uses CLOCK_REALTIME.
    std::optional<GpsTime> reference;
  };
  explicit EpochAssembler(Config config) : config_(config) {}

  /// GPS time of a decoded sentence's UTC time (nullopt: no time field, invalid date/time).
  /// Updates the dating reference when the sentence has a date.
  std::optional<GpsTime> gps_time(const Message& m);

  /// The TimeMessage a trusted sentence yields: GGA, RMC, ZDA, GNS, PJK, GGK with a time that
  /// converts, and, except ZDA (which has no validity flag), a valid fix. Call once per
  /// sentence, before add().
  std::optional<log::TimeMessage> time_message(const Message& m);

  /// Adds a trusted decoded sentence that arrived (first byte) at `arrival`. Returns true when
  /// this sentence completed the previous epoch with a fix: read it with fix()/fix_host_time().
  bool add(const Message& m, HostTime arrival);
  /// Completes the pending epoch. True when it had a fix (read fix()).
  bool flush();

  const log::GpsFix& fix() const { return done_; }
  /// Arrival host time of the first sentence of the completed epoch.
  HostTime fix_host_time() const { return done_host_; }

 private:
  void start(int64_t ns_of_day, HostTime arrival);
  void merge(const Message& m);

  Config config_;
  std::optional<GpsTime> last_dated_;
  bool pending_ = false;
  bool pending_valid_ = false;
  int64_t pending_key_ = 0;
  HostTime pending_host_;
  std::optional<GpsTime> pending_epoch_;
  log::GpsFix cur_;
  log::GpsFix done_;
  HostTime done_host_;
};

}  // namespace trolley::nmea
