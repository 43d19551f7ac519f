#include "drivers/io/tcp.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

#include "drivers/io/fd_read.hpp"

namespace trolley::io {

TcpStream::TcpStream(TcpConfig config)
    : config_(std::move(config)),
      char_time_(config_.line_baud == 0 ? Duration{}
                                        : Duration::from_ns((10'000'000'000ll + config_.line_baud / 2) / config_.line_baud)) {}

TcpStream::~TcpStream() { close(); }

namespace {
/// Non-blocking connect to one address, waiting at most `timeout`. Returns fd or -1 (+error).
int connect_one(const addrinfo* ai, Duration timeout, std::string& error) {
  const int fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, ai->ai_protocol);
  if (fd < 0) {
    error = detail::errno_text("socket", errno);
    return -1;
  }
  if (::connect(fd, ai->ai_addr, ai->ai_addrlen) != 0) {
    if (errno != EINPROGRESS) {
      error = detail::errno_text("connect", errno);
      ::close(fd);
      return -1;
    }
    pollfd p{fd, POLLOUT, 0};
    const int ms = static_cast<int>(timeout.ns() / 1000000);
    int pr;
    do {
      pr = ::poll(&p, 1, ms);
    } while (pr < 0 && errno == EINTR);
    if (pr == 0) {
      error = "connect: timeout after " + std::to_string(ms) + " ms";
      ::close(fd);
      return -1;
    }
    int soerr = 0;
    socklen_t len = sizeof soerr;
    if (pr < 0 || ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &soerr, &len) != 0 || soerr != 0) {
      error = detail::errno_text("connect", pr < 0 ? errno : soerr);
      ::close(fd);
      return -1;
    }
  }
  return fd;
}
}  // namespace

bool TcpStream::open(std::string& error) {
  close();
  if (config_.host.empty() || config_.port == 0) {
    error = "host/port: not configured";
    return false;
  }
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string port = std::to_string(config_.port);
  if (const int rc = ::getaddrinfo(config_.host.c_str(), port.c_str(), &hints, &res); rc != 0) {
    error = std::string("resolve: ") + gai_strerror(rc);
    return false;
  }
  int fd = -1;
  for (const addrinfo* ai = res; ai != nullptr && fd < 0; ai = ai->ai_next) fd = connect_one(ai, config_.connect_timeout, error);
  ::freeaddrinfo(res);
  if (fd < 0) return false;
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  if (config_.keepalive) {
    const int idle = 5, interval = 1, count = 3;
    ::setsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &one, sizeof one);
    ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle, sizeof idle);
    ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPINTVL, &interval, sizeof interval);
    ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPCNT, &count, sizeof count);
  }
  fd_ = fd;
  return true;
}

void TcpStream::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

ReadResult TcpStream::read(std::span<std::byte> buf, Duration timeout) {
  if (fd_ < 0) {
    ReadResult r;
    r.status = ReadResult::Status::Closed;
    r.error = "not open";
    return r;
  }
  return detail::poll_read(fd_, buf, timeout, char_time_);
}

bool TcpStream::write(std::span<const std::byte> data, std::string& error) {
  if (fd_ < 0) {
    error = "not open";
    return false;
  }
  return detail::write_all(fd_, data, Duration::from_s(2), error);
}

std::string TcpStream::describe() const { return "tcp://" + config_.host + ":" + std::to_string(config_.port); }

}  // namespace trolley::io
