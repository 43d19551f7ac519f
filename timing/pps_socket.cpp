#include "timing/pps_socket.hpp"

#include <errno.h>
#include <poll.h>
#include <stddef.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>

namespace trolley::timing {
namespace {

void put_u64(std::byte* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::byte>((v >> (8 * i)) & 0xffu);
}
uint64_t get_u64(const std::byte* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return v;
}

// Fills a sockaddr_un; '@' prefix = abstract namespace. Returns the address length or 0.
socklen_t make_addr(const std::string& path, sockaddr_un& a) {
  std::memset(&a, 0, sizeof a);
  a.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof a.sun_path) return 0;
  std::memcpy(a.sun_path, path.data(), path.size());
  if (path[0] == '@') a.sun_path[0] = '\0';
  return static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + path.size() + (path[0] == '@' ? 0 : 1));
}

std::string errno_text(const char* what) { return std::string(what) + ": " + strerror(errno); }

}  // namespace

void encode_pps_datagram(const PpsDatagram& d, std::span<std::byte, kPpsDatagramSize> out) {
  std::memset(out.data(), 0, out.size());
  std::memcpy(out.data(), kPpsDatagramMagic.data(), 4);
  out[4] = std::byte{kPpsDatagramVersion};
  out[5] = std::byte{static_cast<uint8_t>(d.assert_edge ? 1 : 0)};
  out[6] = std::byte{static_cast<uint8_t>(d.domain)};
  out[7] = std::byte{d.flags};
  put_u64(out.data() + 8, d.sequence);
  put_u64(out.data() + 16, static_cast<uint64_t>(d.stamp_ns));
}

PpsDecodeStatus decode_pps_datagram(std::span<const std::byte> in, PpsDatagram& out) {
  if (in.size() != kPpsDatagramSize) return PpsDecodeStatus::WrongSize;
  if (std::memcmp(in.data(), kPpsDatagramMagic.data(), 4) != 0) return PpsDecodeStatus::BadMagic;
  if (std::to_integer<uint8_t>(in[4]) != kPpsDatagramVersion) return PpsDecodeStatus::BadVersion;
  const auto edge = std::to_integer<uint8_t>(in[5]);
  if (edge > 1) return PpsDecodeStatus::BadEdge;
  const auto domain = std::to_integer<uint8_t>(in[6]);
  if (domain < 1 || domain > 3) return PpsDecodeStatus::BadDomain;
  out.assert_edge = edge == 1;
  out.domain = static_cast<PpsClockDomain>(domain);
  out.flags = std::to_integer<uint8_t>(in[7]);
  out.sequence = get_u64(in.data() + 8);
  out.stamp_ns = static_cast<int64_t>(get_u64(in.data() + 16));
  return PpsDecodeStatus::Ok;
}

SocketPpsSource::SocketPpsSource(const std::string& path, HostClocks& clocks) : path_(path), clocks_(clocks) {
  sockaddr_un a{};
  const socklen_t len = make_addr(path, a);
  if (len == 0) {
    error_ = "socket path empty or too long: " + path;
    return;
  }
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    error_ = errno_text("socket");
    return;
  }
  if (path[0] != '@') ::unlink(path.c_str());
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), len) != 0) {
    error_ = errno_text(("bind " + path).c_str());
    ::close(fd_);
    fd_ = -1;
  }
}

SocketPpsSource::~SocketPpsSource() {
  if (fd_ >= 0) {
    ::close(fd_);
    if (!path_.empty() && path_[0] != '@') ::unlink(path_.c_str());
  }
}

std::optional<PpsEdge> SocketPpsSource::wait(Duration timeout) {
  if (fd_ < 0) return std::nullopt;
  const HostTime deadline = clocks_.monotonic() + timeout;
  for (;;) {
    const int64_t left_ms = (deadline - clocks_.monotonic()).ns() / 1000000;
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left_ms < 0 ? 0 : left_ms));
    if (r < 0) {
      if (errno == EINTR) continue;
      ++stats_.errors;
      error_ = errno_text("poll");
      return std::nullopt;
    }
    if (r == 0) {
      ++stats_.timeouts;
      return std::nullopt;
    }
    std::array<std::byte, kPpsDatagramSize + 1> buf{};  // +1 detects oversize datagrams
    const ssize_t n = ::recv(fd_, buf.data(), buf.size(), MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      ++stats_.errors;
      error_ = errno_text("recv");
      return std::nullopt;
    }
    PpsDatagram d;
    if (decode_pps_datagram(std::span<const std::byte>(buf.data(), static_cast<size_t>(n)), d) !=
        PpsDecodeStatus::Ok) {
      ++stats_.malformed;
      error_ = "malformed PPS datagram";
      continue;
    }
    uint64_t& expect = next_seq_[d.assert_edge ? 0 : 1];
    if (expect != 0 && d.sequence > expect) stats_.missed_edges += d.sequence - expect;
    expect = d.sequence + 1;
    PpsEdge e;
    e.source_sequence = d.sequence;
    e.assert_edge = d.assert_edge;
    e.domain = d.domain;
    e.raw_stamp_ns = d.stamp_ns;
    convert_to_host(e, clocks_);
    ++stats_.edges;
    return e;
  }
}

PpsSocketSender::PpsSocketSender(const std::string& path) : path_(path) {
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
}
PpsSocketSender::~PpsSocketSender() {
  if (fd_ >= 0) ::close(fd_);
}
bool PpsSocketSender::send(const PpsDatagram& d) {
  sockaddr_un a{};
  const socklen_t len = make_addr(path_, a);
  if (fd_ < 0 || len == 0) return false;
  std::array<std::byte, kPpsDatagramSize> buf{};
  encode_pps_datagram(d, buf);
  return ::sendto(fd_, buf.data(), buf.size(), MSG_DONTWAIT | MSG_NOSIGNAL, reinterpret_cast<const sockaddr*>(&a),
                  len) == static_cast<ssize_t>(buf.size());
}

}  // namespace trolley::timing
