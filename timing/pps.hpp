#pragma once
// PPS sources: one interface for the three ways a 1PPS edge reaches the host.
//
//   KernelPpsSource  RFC 2783 PPS API (/dev/ppsN, <sys/timepps.h>): the kernel stamps the edge in
//                    its interrupt handler with CLOCK_REALTIME; converted to HostTime here.
//   GpioPpsSource    a GPIO line through libgpiod 1.6 (v1 uAPI line events): stamped by the
//                    kernel with CLOCK_MONOTONIC on kernels >= 5.7 (CLOCK_REALTIME before).
//   SocketPpsSource  simulated edges from a Unix datagram socket (timing/pps_socket.hpp).
//
// Each edge carries its own kernel (or simulator) timestamp and sequence number, so the latency
// with which user space learns of it does not matter. A source reports every edge it sees; the
// choice of edge and the pairing with GPS seconds is the clock discipline's (timing/clock_model.hpp).
//
// Conversion CLOCK_REALTIME -> CLOCK_MONOTONIC ("bracketing"): read MONOTONIC, REALTIME,
// MONOTONIC; offset = real - (mono1 + mono2) / 2, conversion uncertainty = (mono2 - mono1) / 2
// (typically 20..100 ns). The conversion is done right after the edge is fetched, so a
// CLOCK_REALTIME slew between edge and conversion adds (slew rate) x (fetch latency): at the
// kernel's maximum NTP slew of 500 ppm and 1 ms latency, 0.5 us; a CLOCK_REALTIME *step* in that
// interval is not detectable here and shows up as an outlier pulse in the clock model.
#include <cstdint>
#include <optional>
#include <string>

#include "timing/time.hpp"

namespace trolley::timing {

/// Clock in which a raw edge stamp is expressed. Values mirror log::ClockDomain.
enum class PpsClockDomain : uint8_t {
  Monotonic = 1,  ///< CLOCK_MONOTONIC (GPIO events on kernels >= 5.7)
  Realtime = 2,   ///< CLOCK_REALTIME (kernel PPS API, GPIO on old kernels)
  Simulated = 3,  ///< a simulator's stamp, already in this host's CLOCK_MONOTONIC
};

/// One PPS edge. Fields mirror log::PpsEvent (plus the converted host time, which the log keeps
/// in the record header), so the daemon converts 1:1.
struct PpsEdge {
  uint64_t source_sequence = 0;  ///< the kernel's / source's own edge counter
  bool assert_edge = true;       ///< true = assert (on-time) edge, false = clear edge
  PpsClockDomain domain = PpsClockDomain::Monotonic;
  int64_t raw_stamp_ns = 0;      ///< the edge in `domain`, ns
  HostTime t_host;               ///< the edge in CLOCK_MONOTONIC
  Duration conversion_uncertainty;  ///< half-width of the domain conversion bracket (0 if none)
};

/// Counters every source keeps (monotonic, never reset).
struct PpsSourceStats {
  uint64_t edges = 0;           ///< edges returned by wait()
  uint64_t missed_edges = 0;    ///< gaps in the source's sequence numbers
  uint64_t malformed = 0;       ///< undecodable input (datagrams, short event reads)
  uint64_t rejected_width = 0;  ///< GPIO: assert edges rejected by the pulse-width check
  uint64_t errors = 0;          ///< system-call failures
  uint64_t timeouts = 0;        ///< wait() calls that saw no edge
};

/// A source of PPS edges. Not thread-safe: one reader thread.
class PpsSource {
 public:
  virtual ~PpsSource() = default;
  /// Waits up to `timeout` for the next edge. nullopt on timeout or error (see last_error()).
  virtual std::optional<PpsEdge> wait(Duration timeout) = 0;
  virtual const PpsSourceStats& stats() const = 0;
  /// Text of the last error ("" if none since construction); for DeviceStatus records.
  virtual const std::string& last_error() const = 0;
};

/// Seam for the host clocks, so that tests can give CLOCK_REALTIME an arbitrary offset.
class HostClocks {
 public:
  virtual ~HostClocks() = default;
  virtual HostTime monotonic() { return host_now(); }
  virtual UnixTime realtime() { return unix_now(); }
};

/// The system clocks.
HostClocks& system_clocks();

/// Result of bracketing CLOCK_REALTIME between two CLOCK_MONOTONIC reads.
struct RealtimeToHost {
  Duration offset;       ///< realtime - monotonic
  Duration uncertainty;  ///< (mono2 - mono1) / 2
};
/// Brackets once (takes the tightest of `tries` brackets).
RealtimeToHost bracket_realtime(HostClocks& clocks, int tries = 3);

/// Converts a raw stamp to HostTime (Realtime via a fresh bracket; Monotonic/Simulated as is).
void convert_to_host(PpsEdge& edge, HostClocks& clocks);

}  // namespace trolley::timing
