#pragma once
// TCP client as a ByteStream (NMEA over TCP, Ethernet serial servers, later scanners): connect
// with a timeout, TCP_NODELAY and keep-alive; the reconnect policy is ReconnectingStream's.
#include <cstdint>
#include <string>

#include "drivers/io/stream.hpp"

namespace trolley::io {

struct TcpConfig {
  std::string host;               ///< name or address
  uint16_t port = 0;
  Duration connect_timeout = Duration::from_s(2);
  /// Baud rate of the serial line behind a serial-to-Ethernet converter, used for back-dating
  /// the first byte like a local serial port (10 bits per byte). 0 = native TCP device: the
  /// first byte's time is the read return time (no line time to account for).
  uint32_t line_baud = 0;
  /// Keep-alive probes so that a peer that vanished without FIN is noticed (idle 5 s, 3 × 1 s).
  bool keepalive = true;
};

class TcpStream final : public ByteStream {
 public:
  explicit TcpStream(TcpConfig config);
  ~TcpStream() override;
  TcpStream(const TcpStream&) = delete;
  TcpStream& operator=(const TcpStream&) = delete;

  bool open(std::string& error) override;
  void close() override;
  bool is_open() const override { return fd_ >= 0; }
  ReadResult read(std::span<std::byte> buf, Duration timeout) override;
  bool write(std::span<const std::byte> data, std::string& error) override;
  std::string describe() const override;

 private:
  TcpConfig config_;
  Duration char_time_;
  int fd_ = -1;
};

}  // namespace trolley::io
