#pragma once
// GPIO line events through libgpiod 1.6 (GPIO uAPI v1): lines requested for both edges, each line
// with its own event fd delivering `struct gpioevent_data` {u64 timestamp ns; u32 id} (16 bytes;
// id 1 = rising, 2 = falling). Since Linux 5.7 the v1 timestamp is CLOCK_MONOTONIC (before, it
// was CLOCK_REALTIME: trolley needs Linux >= 5.7 for GPIO encoders).
// Events are parsed with libgpiod's own gpiod_line_event_read_fd_multiple(), so the test seam
// (pipes carrying gpioevent_data) exercises the library's parsing of the kernel layout.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "timing/time.hpp"

struct gpiod_chip;

namespace trolley::io {

struct GpioEdge {
  HostTime timestamp;             ///< kernel timestamp of the edge
  uint8_t line = 0;               ///< index into the requested offsets
  bool rising = false;
};

class GpioLines {
 public:
  GpioLines() = default;
  ~GpioLines();
  GpioLines(const GpioLines&) = delete;
  GpioLines& operator=(const GpioLines&) = delete;

  /// Opens `chip` ("gpiochip0", "/dev/gpiochip0" or "0") and requests `offsets` as inputs with
  /// both-edge events. `levels` receives the current line levels. False with `error`.
  bool open(const std::string& chip, std::span<const unsigned> offsets, const std::string& consumer,
            std::vector<bool>& levels, std::string& error);
  /// Test seam: one fd per line, each delivering gpioevent_data records. Takes ownership.
  void attach(std::span<const int> fds);
  void close();
  bool is_open() const { return !fds_.empty(); }

  enum class Status { Events, Timeout, Error };
  /// Waits up to `timeout` on all lines, reads every available event (up to 16 per line, the
  /// kernel's queue depth) and returns them sorted by timestamp in `out` (cleared first;
  /// capacity reserved at open, so no allocation in steady state).
  Status read(std::vector<GpioEdge>& out, Duration timeout, std::string& error);

 private:
  gpiod_chip* chip_ = nullptr;
  std::vector<int> fds_;
  bool own_fds_ = false;
};

}  // namespace trolley::io
