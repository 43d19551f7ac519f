#pragma once
// Simulated PPS over a Unix datagram socket: the wire format, its codec, a receiving PpsSource
// and a sender for the simulator (`trolley-sim` device mode).
//
// Datagram (one edge per datagram, 32 bytes, little endian):
//   off size field
//    0   4   magic        "TPPS" = bytes 54 50 50 53
//    4   1   version      1
//    5   1   edge         1 = assert, 0 = clear
//    6   1   domain       PpsClockDomain: 1 monotonic, 2 realtime, 3 simulated (= host monotonic)
//    7   1   flags        0 (reserved; receivers ignore unknown bits)
//    8   8   sequence     u64, the source's edge counter (assert and clear counted separately,
//                         as the kernel does)
//   16   8   stamp_ns     i64, the edge time in `domain`
//   24   8   reserved     0
// The stamp is taken by the sender at the (simulated) edge, as the kernel would, so socket
// latency does not enter the time. A receiver rejects wrong size, magic, version, edge, domain.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "timing/pps.hpp"

namespace trolley::timing {

inline constexpr size_t kPpsDatagramSize = 32;
inline constexpr uint8_t kPpsDatagramVersion = 1;
inline constexpr std::array<std::byte, 4> kPpsDatagramMagic{std::byte{'T'}, std::byte{'P'}, std::byte{'P'},
                                                             std::byte{'S'}};

/// The fields of one datagram.
struct PpsDatagram {
  uint64_t sequence = 0;
  bool assert_edge = true;
  PpsClockDomain domain = PpsClockDomain::Monotonic;
  int64_t stamp_ns = 0;
  uint8_t flags = 0;
};

enum class PpsDecodeStatus : uint8_t { Ok, WrongSize, BadMagic, BadVersion, BadEdge, BadDomain };

/// Writes exactly kPpsDatagramSize bytes.
void encode_pps_datagram(const PpsDatagram& d, std::span<std::byte, kPpsDatagramSize> out);
/// Decodes one datagram; never throws, `out` is only written on Ok.
[[nodiscard]] PpsDecodeStatus decode_pps_datagram(std::span<const std::byte> in, PpsDatagram& out);

/// Receives simulated edges on a bound Unix datagram socket. A path starting with '@' is in the
/// abstract namespace (no file). Construction binds (removing a stale socket file first); check
/// ok() / last_error().
class SocketPpsSource final : public PpsSource {
 public:
  explicit SocketPpsSource(const std::string& path, HostClocks& clocks = system_clocks());
  ~SocketPpsSource() override;
  SocketPpsSource(const SocketPpsSource&) = delete;
  SocketPpsSource& operator=(const SocketPpsSource&) = delete;

  bool ok() const { return fd_ >= 0; }
  std::optional<PpsEdge> wait(Duration timeout) override;
  const PpsSourceStats& stats() const override { return stats_; }
  const std::string& last_error() const override { return error_; }

 private:
  int fd_ = -1;
  std::string path_;
  HostClocks& clocks_;
  PpsSourceStats stats_;
  std::string error_;
  uint64_t next_seq_[2] = {0, 0};  // expected next sequence per edge kind (0 = none seen)
};

/// Sends datagrams to a SocketPpsSource (for the simulator and tests).
class PpsSocketSender {
 public:
  explicit PpsSocketSender(const std::string& path);
  ~PpsSocketSender();
  PpsSocketSender(const PpsSocketSender&) = delete;
  PpsSocketSender& operator=(const PpsSocketSender&) = delete;
  bool ok() const { return fd_ >= 0; }
  /// false if the datagram could not be sent (receiver not bound yet, queue full); errno kept.
  bool send(const PpsDatagram& d);

 private:
  int fd_ = -1;
  std::string path_;
};

}  // namespace trolley::timing
