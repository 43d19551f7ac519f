#pragma once
// NMEA 0183 framing: finds sentences in an arbitrary byte stream (partial sentences across reads,
// garbage between sentences, line noise, packet collisions) and verifies their checksums.
//
// Pure codec: no Linux headers, no allocation (one fixed buffer), never throws. Bytes are pushed
// one at a time; push() returns true when a frame (good or bad) is complete and frame() holds it
// until the next push(). Every byte fed is accounted for: it belongs to a reported frame, is a
// line terminator, or is counted as garbage.
//
// Rules (issue 3):
//  - a sentence starts with '$' (or '!', the encapsulation start) and ends at CR or LF;
//  - the checksum is '*' followed by exactly two hex digits (upper or lower case), the XOR of every
//    character strictly between the start character and '*';
//  - a sentence without '*hh' is reported as NoChecksum: flagged, never trusted;
//  - a start character inside a sentence aborts it (Truncated) and begins a new one, which is how
//    gpsd resynchronises on packet collisions (see gpsd's isync.log);
//  - more than kMaxSentenceChars characters before the terminator: TooLong, the rest of the line
//    is discarded (and counted with the frame, not as garbage);
//  - a control or non-ASCII byte inside a sentence: BadCharacter, rest of the line discarded.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace trolley::nmea {

/// Longest sentence accepted, counted from the start character to the last checksum digit, CR LF
/// excluded. NMEA 0183 allows 82 characters including CR LF; Trimble PTNL and multi-constellation
/// sentences exceed that in practice, so the limit is 130 as issue 3 specifies.
inline constexpr size_t kMaxSentenceChars = 130;

enum class FrameStatus : uint8_t {
  Ok = 0,           ///< checksum present and correct: the only trusted status
  NoChecksum,       ///< terminated without '*hh': flagged, not trusted
  BadChecksum,      ///< '*hh' present but not equal to the computed XOR
  BadChecksumField, ///< '*' not followed by exactly two hex digits before the terminator
  TooLong,          ///< longer than kMaxSentenceChars; text holds the first kMaxSentenceChars
  Truncated,        ///< a new start character (or end of input) arrived before the terminator
  BadCharacter,     ///< a control / non-ASCII byte inside the sentence
};

/// Short lower-case name ("ok", "no_checksum", "bad_checksum", ...), for logs and JSON.
std::string_view frame_status_name(FrameStatus s);

struct Frame {
  /// The sentence from its start character to the last checksum digit, without CR LF. A view
  /// into the framer: valid until the next push()/finish()/reset().
  std::string_view text;
  FrameStatus status = FrameStatus::Ok;
  /// Stream offset (bytes pushed before it) of the start character.
  uint64_t offset = 0;
  /// Checksum written in the sentence and the one computed (meaningful when a '*hh' was found).
  uint8_t checksum_received = 0;
  uint8_t checksum_computed = 0;
  bool trusted() const { return status == FrameStatus::Ok; }
};

/// Totals since construction (reset() keeps them).
struct FramerCounters {
  uint64_t bytes = 0;             ///< bytes pushed
  uint64_t frames = 0;            ///< frames reported, all statuses
  uint64_t ok = 0;
  uint64_t no_checksum = 0;
  uint64_t bad_checksum = 0;      ///< BadChecksum + BadChecksumField
  uint64_t too_long = 0;
  uint64_t truncated = 0;
  uint64_t bad_character = 0;
  uint64_t garbage_bytes = 0;     ///< bytes outside any sentence other than CR / LF
  /// Frames that are not Ok: what a driver reports as decode errors.
  uint64_t errors() const { return frames - ok; }
};

class Framer {
 public:
  /// Feeds one byte. Returns true when a frame is complete; read it with frame() before pushing
  /// the next byte.
  bool push(std::byte b) { return push(static_cast<unsigned char>(b)); }
  bool push(char c) { return push(static_cast<unsigned char>(c)); }
  bool push(unsigned char c);

  /// End of input: a sentence still in progress is reported (Truncated, or Ok/BadChecksum when
  /// its "*hh" was complete and only the line terminator is missing). Returns true if a frame.
  bool finish();

  /// Forgets a sentence in progress without reporting it (after a reconnect the rest of a
  /// sentence never comes). Counters and the stream offset are kept.
  void reset();

  const Frame& frame() const { return frame_; }
  const FramerCounters& counters() const { return counters_; }
  /// Bytes pushed so far (= offset of the next byte).
  uint64_t offset() const { return counters_.bytes; }
  /// True while a sentence is in progress.
  bool in_sentence() const { return state_ != State::Idle && state_ != State::Discard; }
  /// Stream offset of the start character of the sentence in progress (meaningful while
  /// in_sentence()).
  uint64_t sentence_offset() const { return start_offset_; }

 private:
  enum class State : uint8_t { Idle, Body, Checksum, Discard };
  void start(unsigned char c);
  bool emit(FrameStatus s);
  /// Status of a sentence whose checksum part is buf_[star_+1, len_).
  FrameStatus checksum_status();

  std::array<char, kMaxSentenceChars> buf_{};
  std::array<char, kMaxSentenceChars> out_{};
  size_t len_ = 0;
  size_t star_ = 0;     ///< index of '*' in buf_
  uint8_t xor_ = 0;
  uint64_t start_offset_ = 0;
  State state_ = State::Idle;
  Frame frame_;
  FramerCounters counters_;
};

}  // namespace trolley::nmea
