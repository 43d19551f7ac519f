#pragma once
// Arrival host time of an NMEA sentence, one rule for the live driver (NmeaDriver), the offline
// loader (processing/pipeline/load.cpp) and `trolley-log timing`.
//
// Pure codec: no Linux headers, no allocation, never throws.
//
// Why the chunk that holds the start character: a RawBytes record (a read) carries the host time
// of its own first byte (docs/log-format.md), back-dated by the transport from the read's return
// over that read's bytes at the line rate. Within one read the bytes arrived back to back, so the
// start character at index i of the read arrived at first_byte + i x char_time. Two reads are two
// independent estimates: nothing says the line was busy between them, so back-dating a sentence
// from the read that delivered its end across the earlier read's bytes would assume a contiguity
// the log does not record, and adds the later read's latency to the sentence's time.
#include <cstdint>
#include <span>

#include "drivers/nmea/framer.hpp"
#include "timing/time.hpp"

namespace trolley::nmea {

/// One read as logged: the host time of its first byte and the stream offset of that byte
/// (bytes of the same stream before it).
struct ChunkStart {
  uint64_t offset = 0;
  HostTime first_byte;
};

/// Arrival of a sentence whose start character is at stream offset `sentence_offset`, which must
/// lie in `chunk` (the read holding the start character): chunk.first_byte + (sentence_offset -
/// chunk.offset) x char_time. This is the host time of the sentence's first byte, the time a
/// TimeMessage and a GpsFix carry.
constexpr HostTime sentence_arrival(const ChunkStart& chunk, uint64_t sentence_offset, Duration char_time) {
  return chunk.first_byte + char_time * static_cast<int64_t>(sentence_offset - chunk.offset);
}

/// Line time of one character at `baud` for `bits_per_char` bits (start + data + parity + stop;
/// 10 for 8N1), rounded to the nanosecond as io::char_time rounds it, so that an offline reader
/// that knows only the logged baud rate gets the live driver's char_time; 0 for baud 0 (TCP).
constexpr Duration line_char_time(uint64_t baud, uint64_t bits_per_char = 10) {
  return baud == 0 ? Duration{} : Duration::from_ns(static_cast<int64_t>((bits_per_char * 1000000000ull + baud / 2) / baud));
}

/// A Framer fed by whole reads, which stamps each frame with sentence_arrival(). Remembers the
/// read in which the sentence in progress started, so a sentence split over any number of reads
/// gets the time of the read that holds its start character. No allocation.
class TimedFramer {
 public:
  explicit TimedFramer(Duration char_time) : char_time_(char_time) {}

  /// Pushes one read (`first_byte`: host time of data[0]); calls on_frame(const Frame&, HostTime
  /// arrival) for every frame completed, in stream order. The Frame is valid during the call only.
  template <class OnFrame>
  void feed(HostTime first_byte, std::span<const std::byte> data, OnFrame&& on_frame) {
    const ChunkStart chunk{framer_.offset(), first_byte};
    for (const std::byte b : data) {
      if (!framer_.push(b)) continue;
      const Frame& f = framer_.frame();
      // Only the sentence in progress when this read began can have started before it.
      on_frame(f, sentence_arrival(f.offset >= chunk.offset ? chunk : open_, f.offset, char_time_));
    }
    if (framer_.in_sentence() && framer_.sentence_offset() >= chunk.offset) open_ = chunk;
  }

  /// End of input: reports a sentence still in progress (see Framer::finish()).
  template <class OnFrame>
  void finish(OnFrame&& on_frame) {
    if (framer_.finish()) on_frame(framer_.frame(), sentence_arrival(open_, framer_.frame().offset, char_time_));
  }

  /// Forgets a sentence in progress (see Framer::reset()).
  void reset() { framer_.reset(); }

  const Framer& framer() const { return framer_; }
  Duration char_time() const { return char_time_; }

 private:
  Framer framer_;
  Duration char_time_;
  ChunkStart open_;  ///< the read holding the start of the sentence in progress
};

}  // namespace trolley::nmea
