#pragma once
// Internal: the poll()+read() step shared by the fd-based streams, with the arrival stamping rule
// of stream.hpp. Linux only; not for codecs.
#include <cstddef>
#include <span>
#include <string>

#include "drivers/io/stream.hpp"

namespace trolley::io::detail {

/// Waits up to `timeout` for `fd` to become readable, reads once and stamps: read_return_time =
/// CLOCK_MONOTONIC right after read() returned, first_byte_time = that minus bytes × char_time.
/// Hang-up, EOF, EIO/ENXIO/ENODEV/ECONNRESET → Closed; EINTR/EAGAIN → Timeout.
ReadResult poll_read(int fd, std::span<std::byte> buf, Duration timeout, Duration char_time);

/// Writes everything, waiting for POLLOUT up to `timeout` in total.
bool write_all(int fd, std::span<const std::byte> data, Duration timeout, std::string& error);

/// "what: strerror(errno) (ENAME)".
std::string errno_text(const char* what, int err);

}  // namespace trolley::io::detail
