#include "drivers/io/gpio.hpp"

#include <gpiod.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

#include "drivers/io/fd_read.hpp"

namespace trolley::io {

namespace {
constexpr unsigned kKernelQueue = 16;  // GPIO uAPI v1 per-line kfifo depth
}

GpioLines::~GpioLines() { close(); }

bool GpioLines::open(const std::string& chip, std::span<const unsigned> offsets, const std::string& consumer,
                     std::vector<bool>& levels, std::string& error) {
  close();
  if (offsets.empty() || offsets.size() > GPIOD_LINE_BULK_MAX_LINES) {
    error = "offsets: need 1.." + std::to_string(GPIOD_LINE_BULK_MAX_LINES);
    return false;
  }
  chip_ = gpiod_chip_open_lookup(chip.c_str());
  if (chip_ == nullptr) {
    error = detail::errno_text(("gpiod_chip_open_lookup " + chip).c_str(), errno);
    return false;
  }
  gpiod_line_bulk bulk;
  std::vector<unsigned> offs(offsets.begin(), offsets.end());
  if (gpiod_chip_get_lines(chip_, offs.data(), static_cast<unsigned>(offs.size()), &bulk) != 0) {
    error = detail::errno_text("gpiod_chip_get_lines", errno);
    close();
    return false;
  }
  if (gpiod_line_request_bulk_both_edges_events(&bulk, consumer.c_str()) != 0) {
    error = detail::errno_text("gpiod_line_request_bulk_both_edges_events", errno);
    close();
    return false;
  }
  std::vector<int> values(offs.size(), 0);
  if (gpiod_line_get_value_bulk(&bulk, values.data()) != 0) {
    error = detail::errno_text("gpiod_line_get_value_bulk", errno);
    close();
    return false;
  }
  levels.assign(offs.size(), false);
  for (size_t i = 0; i < offs.size(); ++i) {
    levels[i] = values[i] != 0;
    fds_.push_back(gpiod_line_event_get_fd(gpiod_line_bulk_get_line(&bulk, static_cast<unsigned>(i))));
  }
  own_fds_ = false;  // libgpiod closes them with the chip
  return true;
}

void GpioLines::attach(std::span<const int> fds) {
  close();
  fds_.assign(fds.begin(), fds.end());
  own_fds_ = true;
}

void GpioLines::close() {
  if (own_fds_)
    for (int fd : fds_) ::close(fd);
  fds_.clear();
  own_fds_ = false;
  if (chip_ != nullptr) gpiod_chip_close(chip_);
  chip_ = nullptr;
}

GpioLines::Status GpioLines::read(std::vector<GpioEdge>& out, Duration timeout, std::string& error) {
  out.clear();
  if (fds_.empty()) {
    error = "not open";
    return Status::Error;
  }
  pollfd p[GPIOD_LINE_BULK_MAX_LINES];
  for (size_t i = 0; i < fds_.size(); ++i) p[i] = pollfd{fds_[i], POLLIN, 0};
  const int ms = static_cast<int>(std::max<int64_t>(0, timeout.ns() / 1000000));
  const int pr = ::poll(p, static_cast<nfds_t>(fds_.size()), ms);
  if (pr == 0 || (pr < 0 && errno == EINTR)) return Status::Timeout;
  if (pr < 0) {
    error = detail::errno_text("poll", errno);
    return Status::Error;
  }
  for (size_t i = 0; i < fds_.size(); ++i) {
    if ((p[i].revents & POLLIN) == 0) {
      if ((p[i].revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
        error = "line " + std::to_string(i) + ": hang-up";
        return Status::Error;
      }
      continue;
    }
    gpiod_line_event ev[kKernelQueue];
    const int n = gpiod_line_event_read_fd_multiple(fds_[i], ev, kKernelQueue);
    if (n < 0) {
      error = detail::errno_text(("line " + std::to_string(i) + ": read event").c_str(), errno);
      return Status::Error;
    }
    for (int k = 0; k < n; ++k) {
      const int64_t ns = static_cast<int64_t>(ev[k].ts.tv_sec) * 1000000000 + ev[k].ts.tv_nsec;
      out.push_back(GpioEdge{HostTime::from_ns(ns), static_cast<uint8_t>(i),
                             ev[k].event_type == GPIOD_LINE_EVENT_RISING_EDGE});
    }
  }
  // Lines are read one after the other; merge by kernel timestamp so the quadrature decoder sees
  // the true edge sequence. Insertion sort: stable (equal stamps keep line order), no temporary
  // buffer (std::stable_sort allocates one), and fast on these short, per-line sorted runs.
  for (size_t i = 1; i < out.size(); ++i) {
    const GpioEdge e = out[i];
    size_t j = i;
    while (j > 0 && e.timestamp < out[j - 1].timestamp) {
      out[j] = out[j - 1];
      --j;
    }
    out[j] = e;
  }
  return out.empty() ? Status::Timeout : Status::Events;
}

}  // namespace trolley::io
