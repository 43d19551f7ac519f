#pragma once
// NMEA receiver driver: binds an io::ByteStream (serial port, TCP client, pty) to the NMEA codec
// and pushes, per read and per sentence:
//   - RawBytes: the bytes exactly as the stream returned them; host time = first byte of the read
//     (ReadResult::first_byte_time, already back-dated by the transport);
//   - TimeMessage: for every trusted sentence that reports a GPS second (GGA, RMC, ZDA, GNS,
//     PTNL,PJK, PTNL,GGK; see EpochAssembler::time_message), host time = arrival of the
//     sentence's '$' = first_byte_time of the read holding it + (its offset in that read) ×
//     char_time (nmea::sentence_arrival, the rule processing uses offline);
//   - GpsFix: one per fix epoch (EpochAssembler), host time = arrival of the epoch's first
//     sentence; emitted when the next epoch starts or the line goes quiet for read_timeout;
//   - DeviceStatus: connect, disconnect, open failures, decode errors (bad checksum, missing
//     checksum, too long, truncated, bad field) — counted in status().decode_errors, recorded
//     rate-limited by io::DeviceReporter.
// The stream is reopened with exponential back-off (io::ReconnectingStream) after Closed/Error;
// other drivers are not affected. No allocation per byte or per good sentence after start-up
// (error texts allocate; they are rate-limited).
#include <functional>
#include <mutex>
#include <optional>
#include <stop_token>
#include <vector>

#include "daq/log/records.hpp"
#include "daq/log/sink.hpp"
#include "drivers/driver.hpp"
#include "drivers/io/backoff.hpp"
#include "drivers/io/reporter.hpp"
#include "drivers/io/stream.hpp"
#include "drivers/nmea/arrival.hpp"
#include "drivers/nmea/epoch.hpp"
#include "drivers/nmea/framer.hpp"

namespace trolley::nmea {

struct NmeaDriverConfig {
  /// Line time of one character (io::char_time(serial config): 10 bits / baud for 8N1, e.g.
  /// 86.8 µs at 115 200 Bd); 0 for TCP, where bytes of one read share the read's time.
  Duration char_time;
  /// Longest wait in one read; also the quiet time after which a pending epoch is emitted and
  /// the bound on how late a stop request is noticed.
  Duration read_timeout = Duration::from_ms(100);
  io::BackoffConfig backoff;
  /// Source id of this receiver, copied into TimeMessage::gps_source (the core's id for it).
  uint16_t gps_source = 0;
  /// See EpochAssembler::Config::reference (nullopt: build date / CLOCK_REALTIME).
  std::optional<GpsTime> reference;
  /// Called from the driver thread with every GpsFix pushed (and its host time). Must not block.
  std::function<void(const log::GpsFix&, HostTime)> on_fix;
};

class NmeaDriver final : public drivers::Driver {
 public:
  /// `stream` and `sink` must outlive the driver.
  NmeaDriver(io::ByteStream& stream, log::RecordSink& sink, NmeaDriverConfig config);

  void run(std::stop_token stop) override;
  drivers::DriverStatus status() const override { return reporter_.status(); }

  /// The latest fix pushed and its host time, for `trolleyctl status`; thread-safe.
  std::optional<std::pair<log::GpsFix, HostTime>> latest_fix() const;
  /// Framing totals (bytes, sentences, errors by kind, garbage); thread-safe.
  FramerCounters framer_counters() const;

 private:
  void on_data(const io::ReadResult& r);
  void on_frame(const Frame& f, HostTime arrival);
  void push_fix();
  void flush_epoch();

  io::ByteStream& stream_;
  NmeaDriverConfig config_;
  io::DeviceReporter reporter_;
  TimedFramer framer_;  ///< stamps each sentence with nmea::sentence_arrival()
  EpochAssembler epochs_;
  std::vector<std::byte> buf_;
  std::vector<std::byte> scratch_;
  mutable std::mutex mutex_;
  std::optional<std::pair<log::GpsFix, HostTime>> latest_;
  FramerCounters counters_;
};

}  // namespace trolley::nmea
