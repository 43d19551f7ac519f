#include "drivers/nmea/framer.hpp"

#include <algorithm>

namespace trolley::nmea {
namespace {
bool is_start(unsigned char c) { return c == '$' || c == '!'; }
bool is_end(unsigned char c) { return c == '\r' || c == '\n'; }
bool is_printable(unsigned char c) { return c >= 0x20 && c <= 0x7e; }
int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}
}  // namespace

std::string_view frame_status_name(FrameStatus s) {
  switch (s) {
    case FrameStatus::Ok: return "ok";
    case FrameStatus::NoChecksum: return "no_checksum";
    case FrameStatus::BadChecksum: return "bad_checksum";
    case FrameStatus::BadChecksumField: return "bad_checksum_field";
    case FrameStatus::TooLong: return "too_long";
    case FrameStatus::Truncated: return "truncated";
    case FrameStatus::BadCharacter: return "bad_character";
  }
  return "unknown";
}

void Framer::start(unsigned char c) {
  buf_[0] = static_cast<char>(c);
  len_ = 1;
  star_ = 0;
  xor_ = 0;
  start_offset_ = counters_.bytes - 1;  // the byte being pushed is already counted
  state_ = State::Body;
}

FrameStatus Framer::checksum_status() {
  if (len_ - star_ != 3) return FrameStatus::BadChecksumField;
  const int hi = hex_value(buf_[star_ + 1]);
  const int lo = hex_value(buf_[star_ + 2]);
  if (hi < 0 || lo < 0) return FrameStatus::BadChecksumField;
  frame_.checksum_received = static_cast<uint8_t>(hi * 16 + lo);
  return frame_.checksum_received == xor_ ? FrameStatus::Ok : FrameStatus::BadChecksum;
}

bool Framer::emit(FrameStatus s) {
  std::copy_n(buf_.begin(), len_, out_.begin());
  frame_.text = std::string_view(out_.data(), len_);
  frame_.status = s;
  frame_.offset = start_offset_;
  frame_.checksum_computed = xor_;
  if (s != FrameStatus::Ok && s != FrameStatus::BadChecksum) frame_.checksum_received = 0;
  ++counters_.frames;
  switch (s) {
    case FrameStatus::Ok: ++counters_.ok; break;
    case FrameStatus::NoChecksum: ++counters_.no_checksum; break;
    case FrameStatus::BadChecksum:
    case FrameStatus::BadChecksumField: ++counters_.bad_checksum; break;
    case FrameStatus::TooLong: ++counters_.too_long; break;
    case FrameStatus::Truncated: ++counters_.truncated; break;
    case FrameStatus::BadCharacter: ++counters_.bad_character; break;
  }
  len_ = 0;
  return true;
}

bool Framer::push(unsigned char c) {
  ++counters_.bytes;
  switch (state_) {
    case State::Idle:
      if (is_start(c)) {
        start(c);
      } else if (!is_end(c)) {
        ++counters_.garbage_bytes;
      }
      return false;

    case State::Discard:  // rest of a rejected line: part of the rejected frame, not garbage
      if (is_start(c)) start(c);
      else if (is_end(c)) state_ = State::Idle;
      return false;

    case State::Body:
    case State::Checksum:
      if (is_end(c)) {
        const FrameStatus s = star_ == 0 ? FrameStatus::NoChecksum : checksum_status();
        state_ = State::Idle;
        return emit(s);
      }
      if (is_start(c)) {
        // A complete "*hh" followed directly by a new sentence is a sentence without its CR LF;
        // anything else is a collision: the interrupted sentence is reported as truncated.
        const FrameStatus s = (star_ != 0 && len_ - star_ == 3) ? checksum_status() : FrameStatus::Truncated;
        emit(s);
        start(c);
        return true;
      }
      if (!is_printable(c)) {
        state_ = State::Discard;
        return emit(FrameStatus::BadCharacter);
      }
      if (len_ == kMaxSentenceChars) {
        state_ = State::Discard;
        return emit(FrameStatus::TooLong);
      }
      buf_[len_++] = static_cast<char>(c);
      if (state_ == State::Body) {
        if (c == '*') {
          star_ = len_ - 1;
          state_ = State::Checksum;
        } else if (len_ > 1) {
          xor_ = static_cast<uint8_t>(xor_ ^ c);
        }
      }
      return false;
  }
  return false;
}

bool Framer::finish() {
  if (state_ == State::Discard) state_ = State::Idle;
  if (state_ == State::Idle) return false;
  const FrameStatus s = (star_ != 0 && len_ - star_ == 3) ? checksum_status() : FrameStatus::Truncated;
  state_ = State::Idle;
  return emit(s);
}

void Framer::reset() {
  len_ = 0;
  star_ = 0;
  state_ = State::Idle;
}

}  // namespace trolley::nmea
