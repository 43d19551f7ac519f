#include "timing/pps_gpio.hpp"

#include <errno.h>
#include <gpiod.h>
#include <linux/gpio.h>
#include <poll.h>
#include <string.h>
#include <unistd.h>

#include <cstring>

namespace trolley::timing {

class GpioLine {
 public:
  gpiod_chip* chip = nullptr;
  gpiod_line* line = nullptr;
};

void GpioLineDeleter::operator()(GpioLine* l) const {
  if (!l) return;
  if (l->line) gpiod_line_release(l->line);
  if (l->chip) gpiod_chip_close(l->chip);
  delete l;
}

GpioLinePtr request_gpio_pps_line(const std::string& chip, unsigned offset, const GpioPpsConfig& cfg, int& event_fd,
                                  std::string& error) {
  GpioLinePtr l(new GpioLine);
  l->chip = gpiod_chip_open_lookup(chip.c_str());
  if (!l->chip) {
    error = chip + ": gpiod_chip_open_lookup: " + strerror(errno);
    return nullptr;
  }
  l->line = gpiod_chip_get_line(l->chip, offset);
  if (!l->line) {
    error = chip + ":" + std::to_string(offset) + ": gpiod_chip_get_line: " + strerror(errno);
    return nullptr;
  }
  int rc = 0;
  if (cfg.both_edges) rc = gpiod_line_request_both_edges_events(l->line, "trolleyd-pps");
  else if (cfg.assert_rising) rc = gpiod_line_request_rising_edge_events(l->line, "trolleyd-pps");
  else rc = gpiod_line_request_falling_edge_events(l->line, "trolleyd-pps");
  if (rc != 0) {
    error = chip + ":" + std::to_string(offset) + ": request edge events: " + strerror(errno);
    l->line = nullptr;  // not requested: nothing to release
    return nullptr;
  }
  event_fd = gpiod_line_event_get_fd(l->line);
  return l;
}

GpioPpsSource::GpioPpsSource(int event_fd, const GpioPpsConfig& cfg, GpioLinePtr line, HostClocks& clocks)
    : fd_(event_fd), cfg_(cfg), line_(std::move(line)), clocks_(clocks) {}

std::optional<PpsEdge> GpioPpsSource::on_event(uint64_t stamp_ns, uint32_t id) {
  if (id != GPIOEVENT_EVENT_RISING_EDGE && id != GPIOEVENT_EVENT_FALLING_EDGE) {
    ++stats_.malformed;
    error_ = "gpio event with unknown id " + std::to_string(id);
    return std::nullopt;
  }
  const bool rising = id == GPIOEVENT_EVENT_RISING_EDGE;
  const bool is_assert = rising == cfg_.assert_rising;
  PpsEdge e;
  e.assert_edge = is_assert;
  e.source_sequence = ++seq_[is_assert ? 0 : 1];
  e.domain = cfg_.domain;
  e.raw_stamp_ns = static_cast<int64_t>(stamp_ns);
  convert_to_host(e, clocks_);
  if (!cfg_.both_edges) return is_assert ? std::optional<PpsEdge>(e) : std::nullopt;
  if (is_assert) {
    if (held_) {  // two asserts without a clear: the first cannot be validated
      ++stats_.rejected_width;
      error_ = "assert edge without clear edge";
    }
    held_ = e;
    return std::nullopt;
  }
  // Clear edge: validate the held assert edge by the pulse width.
  if (held_) {
    const Duration width = Duration::from_ns(e.raw_stamp_ns - held_->raw_stamp_ns);
    auto a = held_;
    held_.reset();
    if (width >= cfg_.width_min && width <= cfg_.width_max) {
      ready_ = e;
      return a;
    }
    ++stats_.rejected_width;
    error_ = "pulse width " + std::to_string(width.ns() / 1000) + " us outside window (polarity?)";
  }
  return e;
}

std::optional<PpsEdge> GpioPpsSource::wait(Duration timeout) {
  if (ready_) {
    auto e = ready_;
    ready_.reset();
    ++stats_.edges;
    return e;
  }
  constexpr size_t kEv = sizeof(gpioevent_data);
  const HostTime deadline = clocks_.monotonic() + timeout;
  for (;;) {
    // Decode whole events already buffered.
    while (buf_len_ >= kEv) {
      gpioevent_data ev{};
      std::memcpy(&ev, buf_, kEv);
      std::memmove(buf_, buf_ + kEv, buf_len_ - kEv);
      buf_len_ -= kEv;
      if (auto e = on_event(ev.timestamp, ev.id)) {
        ++stats_.edges;
        return e;
      }
    }
    const int64_t left_ms = (deadline - clocks_.monotonic()).ns() / 1000000;
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left_ms < 0 ? 0 : left_ms));
    if (r < 0) {
      if (errno == EINTR) continue;
      ++stats_.errors;
      error_ = std::string("poll: ") + strerror(errno);
      return std::nullopt;
    }
    if (r == 0) {
      ++stats_.timeouts;
      return std::nullopt;
    }
    const ssize_t n = ::read(fd_, buf_ + buf_len_, sizeof buf_ - buf_len_);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      ++stats_.errors;
      error_ = std::string("read: ") + strerror(errno);
      return std::nullopt;
    }
    if (n == 0) {  // writer closed (pipe seam) or line released
      ++stats_.errors;
      error_ = "gpio event fd closed";
      if (buf_len_ != 0) ++stats_.malformed;
      buf_len_ = 0;
      return std::nullopt;
    }
    buf_len_ += static_cast<size_t>(n);
  }
}

}  // namespace trolley::timing
