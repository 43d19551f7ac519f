#pragma once
// A byte-stream transport (serial port, TCP client, pty): what NMEA, GeoCOM and SICK drivers bind
// to. Implementations live beside this file; tests can supply their own.
#include <cstddef>
#include <span>
#include <string>

#include "timing/time.hpp"

namespace trolley::io {

struct ReadResult {
  enum class Status { Data, Timeout, Closed, Error };
  Status status = Status::Timeout;
  size_t bytes = 0;              ///< bytes placed in the buffer (Status::Data)
  /// Host time of the FIRST byte: taken right after read() returned and back-dated by
  /// bytes × bit-time of the line (10 bits per 8N1 character at the configured baud rate).
  HostTime first_byte_time;
  HostTime read_return_time;     ///< CLOCK_MONOTONIC right after read() returned
  std::string error;             ///< reason for Closed/Error, e.g. "read: EIO (device unplugged)"
};

class ByteStream {
 public:
  virtual ~ByteStream() = default;
  /// (Re)opens the device. On failure returns false and sets `error`; never throws.
  virtual bool open(std::string& error) = 0;
  virtual void close() = 0;
  virtual bool is_open() const = 0;
  /// Waits up to `timeout` for bytes. Closed = the peer/device went away (hang-up, EOF, EIO):
  /// the caller closes and reopens with back-off.
  virtual ReadResult read(std::span<std::byte> buf, Duration timeout) = 0;
  /// Writes all bytes (for devices that take commands). False with `error` on failure.
  virtual bool write(std::span<const std::byte> data, std::string& error) = 0;
  /// Human-readable description for status and logs, e.g. "/dev/ttyUSB0 115200 8N1".
  virtual std::string describe() const = 0;
};

}  // namespace trolley::io
