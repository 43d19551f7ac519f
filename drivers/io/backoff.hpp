#pragma once
// Reconnect pacing shared by every driver: exponential back-off, stop-aware sleeps, and a
// ByteStream wrapper that opens, reads, detects loss and reopens on its own.
#include <cstdint>
#include <span>
#include <stop_token>
#include <string>

#include "drivers/io/stream.hpp"
#include "timing/time.hpp"

namespace trolley::io {

/// Exponential back-off: initial, initial×factor, ... capped at `max`. No jitter: one trolley
/// has one of each device, there is no thundering herd to spread.
struct BackoffConfig {
  Duration initial = Duration::from_ms(100);  ///< first retry delay
  Duration max = Duration::from_s(5);         ///< cap; 5 s keeps an unplugged device's status
                                              ///< records to a handful per minute
  double factor = 2.0;                        ///< growth per failed attempt (>= 1)
};

class Backoff {
 public:
  explicit Backoff(BackoffConfig config = {}) : config_(config), next_(config.initial) {}
  /// The delay to wait before the next attempt; grows the following one.
  Duration next();
  /// After a success: the next failure waits `initial` again.
  void reset() { next_ = config_.initial; failures_ = 0; }
  uint32_t failures() const { return failures_; }

 private:
  BackoffConfig config_;
  Duration next_;
  uint32_t failures_ = 0;
};

/// Sleeps until `deadline` (CLOCK_MONOTONIC, clock_nanosleep TIMER_ABSTIME) in slices of at most
/// 50 ms so that a stop request is honoured promptly. Returns false if stopped first.
bool sleep_until(std::stop_token stop, HostTime deadline);
/// sleep_until(now + d).
bool sleep_for(std::stop_token stop, Duration d);

/// What ReconnectingStream::next() observed.
struct StreamEvent {
  enum class Kind {
    Data,          ///< `read` holds bytes with their stamps
    Timeout,       ///< nothing within the timeout (stream open)
    Connected,     ///< the stream was (re)opened; `text` = describe()
    Disconnected,  ///< the stream went away (hang-up, EOF, EIO, error); `text` = reason
    OpenFailed,    ///< an open attempt failed; `text` = reason; retried after back-off
    Stopped,       ///< stop was requested while waiting
  };
  Kind kind = Kind::Timeout;
  ReadResult read;
  std::string text;
};

/// Drives a ByteStream through open → read ... → loss → back-off → reopen. A driver loops on
/// next() and turns Connected/Disconnected/OpenFailed into DeviceStatus records. Not
/// thread-safe; one per driver thread. The back-off resets at the first data after a reopen,
/// so a device that accepts open() and then fails at once keeps backing off.
class ReconnectingStream {
 public:
  explicit ReconnectingStream(ByteStream& stream, BackoffConfig backoff = {})
      : stream_(stream), backoff_(backoff) {}
  /// One step: opens if closed (after the pending back-off delay), else reads into `buf`
  /// waiting at most `timeout`. Never throws.
  StreamEvent next(std::stop_token stop, std::span<std::byte> buf, Duration timeout);
  /// Successful opens after the first one.
  uint64_t reconnects() const { return reconnects_; }
  uint64_t open_failures() const { return open_failures_; }
  uint64_t disconnects() const { return disconnects_; }

 private:
  ByteStream& stream_;
  Backoff backoff_;
  HostTime retry_at_;
  bool opened_once_ = false;
  bool seen_data_ = false;
  uint64_t reconnects_ = 0, open_failures_ = 0, disconnects_ = 0;
};

}  // namespace trolley::io
