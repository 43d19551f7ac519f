#pragma once
// GPIO PPS source: a GPIO line requested for edge events through libgpiod 1.6. The kernel (v1
// uAPI) queues one `struct gpioevent_data` {u64 timestamp ns, u32 id (1 rising, 2 falling)} per
// edge on the line's event fd, stamped with CLOCK_MONOTONIC on kernels >= 5.7 (CLOCK_REALTIME
// before: set `domain`). This source reads those structs from an fd — the seam: tests write the
// same binary layout into a pipe.
//
// Edge polarity: `assert_rising` says which electrical edge is the on-time (assert) one. When both
// edges are requested, an assert edge is held back until the following clear edge and released
// only if the pulse width (clear - assert) lies in [width_min, width_max]; otherwise it is
// rejected and counted (stats().rejected_width) — a wrong polarity setting shows up as a width of
// about 1 s minus the true width. Clear edges are always returned (for the log).
#include <memory>
#include <string>

#include "timing/pps.hpp"

namespace trolley::timing {

struct GpioPpsConfig {
  bool assert_rising = true;
  bool both_edges = true;                          ///< request both edges, check the width
  Duration width_min = Duration::from_ms(1);       ///< receivers emit 1..200 ms pulses (u-blox 100 ms)
  Duration width_max = Duration::from_ms(500);
  PpsClockDomain domain = PpsClockDomain::Monotonic;  ///< kernel >= 5.7; Realtime before
};

/// One requested GPIO line (libgpiod 1.6). nullptr on failure with `error` set.
class GpioLine;
struct GpioLineDeleter {
  void operator()(GpioLine* l) const;
};
using GpioLinePtr = std::unique_ptr<GpioLine, GpioLineDeleter>;
/// Requests `offset` on `chip` (name, path or number) for edge events; `event_fd` gets the fd.
GpioLinePtr request_gpio_pps_line(const std::string& chip, unsigned offset, const GpioPpsConfig& cfg,
                                  int& event_fd, std::string& error);

class GpioPpsSource final : public PpsSource {
 public:
  /// Reads gpioevent_data from `event_fd` (not owned; keep `line`, if any, alive with the source).
  GpioPpsSource(int event_fd, const GpioPpsConfig& cfg, GpioLinePtr line = nullptr,
                HostClocks& clocks = system_clocks());
  std::optional<PpsEdge> wait(Duration timeout) override;
  const PpsSourceStats& stats() const override { return stats_; }
  const std::string& last_error() const override { return error_; }

 private:
  std::optional<PpsEdge> on_event(uint64_t stamp_ns, uint32_t id);

  int fd_;
  GpioPpsConfig cfg_;
  GpioLinePtr line_;
  HostClocks& clocks_;
  PpsSourceStats stats_;
  std::string error_;
  unsigned char buf_[16 * 8] = {};
  size_t buf_len_ = 0;
  uint64_t seq_[2] = {0, 0};          // assert, clear counters
  std::optional<PpsEdge> held_;       // assert edge waiting for its clear edge
  std::optional<PpsEdge> ready_;      // clear edge to return after a released assert edge
};

}  // namespace trolley::timing
