#pragma once
// Kernel PPS source: the RFC 2783 API of pps-tools (<sys/timepps.h>) on /dev/ppsN.
//
// The kernel stamps each assert (and, if asked, clear) edge with CLOCK_REALTIME and counts it;
// time_pps_fetch() with a timeout blocks until the next edge (PPS_CANWAIT) and returns the latest
// sequence numbers and stamps of both edges. This source turns fetch results into edges: a new
// assert_sequence (or clear_sequence) is a new edge, a jump by more than one counts missed edges.
// The realtime stamp is converted to HostTime by bracketing (timing/pps.hpp, conversion error
// documented there). The ioctl calls sit behind PpsKernelApi so that tests inject fetch results.
#include <memory>
#include <string>

#include "timing/pps.hpp"

namespace trolley::timing {

/// What one time_pps_fetch() returns (the fields of pps_info_t this source uses).
struct PpsFetchResult {
  uint64_t assert_sequence = 0;
  uint64_t clear_sequence = 0;
  UnixTime assert_time;  ///< CLOCK_REALTIME of the last assert edge
  UnixTime clear_time;   ///< CLOCK_REALTIME of the last clear edge
};

/// The ioctl seam: one PPS handle.
class PpsKernelApi {
 public:
  virtual ~PpsKernelApi() = default;
  /// time_pps_fetch() with `timeout`: 0 on success, else an errno value (ETIMEDOUT on timeout).
  virtual int fetch(Duration timeout, PpsFetchResult& out) = 0;
};

/// Opens `device` (e.g. /dev/pps0), creates the RFC 2783 handle and sets capture of assert
/// (and clear) edges with timespec format. nullptr on failure, `error` says why.
std::unique_ptr<PpsKernelApi> open_kernel_pps(const std::string& device, bool capture_clear, std::string& error);

class KernelPpsSource final : public PpsSource {
 public:
  /// `report_clear`: also return clear edges (when the handle captures them).
  KernelPpsSource(std::unique_ptr<PpsKernelApi> api, bool report_clear, HostClocks& clocks = system_clocks());
  std::optional<PpsEdge> wait(Duration timeout) override;
  const PpsSourceStats& stats() const override { return stats_; }
  const std::string& last_error() const override { return error_; }

 private:
  std::unique_ptr<PpsKernelApi> api_;
  bool report_clear_;
  HostClocks& clocks_;
  PpsSourceStats stats_;
  std::string error_;
  bool have_last_ = false;
  PpsFetchResult last_{};
  std::optional<PpsEdge> pending_;  // a second edge found by the same fetch
};

}  // namespace trolley::timing
