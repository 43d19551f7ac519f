#pragma once
// RingSink: the RecordSink a producer (driver, PPS source, clock model) is given. One per
// producer. It owns that producer's SpscRing, stamps every record with the producer's source id,
// a per-source sequence number and the GPS time from a GpsStamper, and implements the loss policy:
//
//   * a full ring never blocks: the record is dropped and counted (records and payload bytes,
//     host times of the first and last record lost);
//   * as soon as space returns, a Gap record (reason 1 = ring full) carrying those counts is pushed
//     before the next record, so the log itself says what was lost, by whom and when.
//
// Sequence numbers count every record the producer offered, including dropped ones and the Gap
// records themselves, so the reader can check: sequence jump before a Gap record ==
// Gap.lost_records.
//
// Threading: push() from exactly one producer thread, unless constructed with
// `multi_producer = true` (the daemon's own source 0: markers, clock model, config blobs from
// several threads), in which case pushes are serialised by a short spin lock. The Recorder thread
// is the only consumer (ring()). Counters may be read from any thread.
#include <atomic>
#include <cstdint>
#include <span>

#include "daq/log/records.hpp"
#include "daq/log/ring.hpp"
#include "daq/log/sink.hpp"

namespace trolley::log {

/// Maps a host time to GPS time with the live clock model. Implemented by the daemon (and by test
/// doubles). Must be callable from every producer thread concurrently and must not block.
class GpsStamper {
 public:
  virtual ~GpsStamper() = default;
  /// GpsTime ns of `t`, or kUnknownTimeNs while unknown. May OR kFlagGpsTimeCoarse /
  /// kFlagGpsTimeHoldover into `flags` to qualify the value.
  virtual int64_t gps_ns(HostTime t, uint32_t& flags) const = 0;
};

/// Snapshot of a RingSink's counters (for status and for the Recorder).
struct RingSinkCounters {
  uint64_t pushed_records = 0;   ///< records accepted into the ring (incl. Gap records)
  uint64_t pushed_bytes = 0;     ///< their payload bytes
  uint64_t lost_records = 0;     ///< records dropped because the ring was full
  uint64_t lost_bytes = 0;       ///< their payload bytes
  uint64_t gaps = 0;             ///< Gap records emitted
  double fill_fraction = 0.0;    ///< ring bytes in use / capacity, now
};

class RingSink final : public RecordSink {
 public:
  /// `stamper` may be null (GPS time unknown). `ring_bytes`: see SpscRing.
  RingSink(uint16_t source, size_t ring_bytes, const GpsStamper* stamper = nullptr,
           bool multi_producer = false);

  bool push(RecordType type, HostTime host_time, std::span<const std::byte> payload,
            uint32_t flags = kFlagNone) override;

  uint16_t source() const { return source_; }
  /// The consumer side (the Recorder's only).
  SpscRing& ring() { return ring_; }
  RingSinkCounters counters() const;
  /// Loss that has been counted but whose Gap record has not been pushed yet.
  bool gap_pending() const { return pending_records_.load(std::memory_order_relaxed) != 0; }

 private:
  bool push_locked(RecordType type, HostTime host_time, std::span<const std::byte> payload,
                   uint32_t flags);
  bool try_emit_gap(HostTime now);
  void lose(HostTime t, size_t bytes);

  const uint16_t source_;
  const GpsStamper* const stamper_;
  const bool multi_producer_;
  std::atomic_flag lock_ = ATOMIC_FLAG_INIT;
  SpscRing ring_;
  uint64_t next_seq_ = 0;
  // Pending (not yet reported) loss; producer-owned, atomics only so status can peek.
  std::atomic<uint64_t> pending_records_{0};
  uint64_t pending_bytes_ = 0;
  HostTime first_lost_, last_lost_;
  std::atomic<uint64_t> pushed_records_{0}, pushed_bytes_{0}, lost_records_{0}, lost_bytes_{0},
      gaps_{0};
};

}  // namespace trolley::log
