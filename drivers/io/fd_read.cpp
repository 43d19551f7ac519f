#include "drivers/io/fd_read.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace trolley::io::detail {

namespace {
const char* errno_name(int err) {
  switch (err) {
    case EIO: return "EIO";
    case ENXIO: return "ENXIO";
    case ENODEV: return "ENODEV";
    case ENOENT: return "ENOENT";
    case EACCES: return "EACCES";
    case EBUSY: return "EBUSY";
    case ECONNRESET: return "ECONNRESET";
    case ECONNREFUSED: return "ECONNREFUSED";
    case ETIMEDOUT: return "ETIMEDOUT";
    case EPIPE: return "EPIPE";
    case EHOSTUNREACH: return "EHOSTUNREACH";
    case ENETUNREACH: return "ENETUNREACH";
    case EINVAL: return "EINVAL";
    case ENOTTY: return "ENOTTY";
    case EBADF: return "EBADF";
    default: return "errno";
  }
}

int poll_ms(Duration timeout) {
  if (timeout.ns() <= 0) return 0;
  const int64_t ms = (timeout.ns() + 999999) / 1000000;
  return ms > 1000000 ? 1000000 : static_cast<int>(ms);
}
}  // namespace

std::string errno_text(const char* what, int err) {
  return std::string(what) + ": " + std::strerror(err) + " (" + errno_name(err) + ")";
}

ReadResult poll_read(int fd, std::span<std::byte> buf, Duration timeout, Duration char_time) {
  ReadResult r;
  pollfd p{fd, POLLIN, 0};
  const int pr = ::poll(&p, 1, poll_ms(timeout));
  if (pr == 0 || (pr < 0 && errno == EINTR)) {
    r.status = ReadResult::Status::Timeout;
    return r;
  }
  if (pr < 0) {
    r.status = ReadResult::Status::Error;
    r.error = errno_text("poll", errno);
    return r;
  }
  if ((p.revents & POLLNVAL) != 0) {
    r.status = ReadResult::Status::Error;
    r.error = "poll: invalid fd";
    return r;
  }
  // POLLHUP may come with POLLIN (data still buffered): read what is there first.
  const ssize_t n = ::read(fd, buf.data(), buf.size());
  const HostTime t = host_now();
  if (n > 0) {
    r.status = ReadResult::Status::Data;
    r.bytes = static_cast<size_t>(n);
    r.read_return_time = t;
    r.first_byte_time = t - char_time * static_cast<int64_t>(n);
    return r;
  }
  if (n == 0) {
    r.status = ReadResult::Status::Closed;
    r.error = "read: end of file (device or peer closed)";
    return r;
  }
  const int err = errno;
  if (err == EAGAIN || err == EINTR) {
    r.status = (p.revents & (POLLHUP | POLLERR)) != 0 ? ReadResult::Status::Closed : ReadResult::Status::Timeout;
    if (r.status == ReadResult::Status::Closed) r.error = "poll: hang-up";
    return r;
  }
  r.status = (err == EIO || err == ENXIO || err == ENODEV || err == ECONNRESET || err == EPIPE ||
              err == ETIMEDOUT || err == EBADF)
                 ? ReadResult::Status::Closed
                 : ReadResult::Status::Error;
  r.error = errno_text("read", err);
  return r;
}

bool write_all(int fd, std::span<const std::byte> data, Duration timeout, std::string& error) {
  const HostTime deadline = host_now() + timeout;
  size_t done = 0;
  while (done < data.size()) {
    // send() with MSG_NOSIGNAL so a vanished TCP peer is an EPIPE, not a SIGPIPE.
    ssize_t n = ::send(fd, data.data() + done, data.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == ENOTSOCK) n = ::write(fd, data.data() + done, data.size() - done);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) {
      error = errno_text("write", errno);
      return false;
    }
    const Duration left = deadline - host_now();
    if (left.ns() <= 0) {
      error = "write: timeout";
      return false;
    }
    pollfd p{fd, POLLOUT, 0};
    if (::poll(&p, 1, poll_ms(left)) < 0 && errno != EINTR) {
      error = errno_text("poll", errno);
      return false;
    }
  }
  return true;
}

}  // namespace trolley::io::detail
