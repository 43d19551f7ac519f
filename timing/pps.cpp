#include "timing/pps.hpp"

namespace trolley::timing {

HostClocks& system_clocks() {
  static HostClocks clocks;
  return clocks;
}

RealtimeToHost bracket_realtime(HostClocks& clocks, int tries) {
  RealtimeToHost best{Duration{}, Duration::from_s(1000)};
  for (int i = 0; i < (tries < 1 ? 1 : tries); ++i) {
    const HostTime m1 = clocks.monotonic();
    const UnixTime r = clocks.realtime();
    const HostTime m2 = clocks.monotonic();
    const Duration half = (m2 - m1) / 2;
    if (half < best.uncertainty) {
      const int64_t mid_ns = m1.ns() + (m2 - m1).ns() / 2;
      best = {Duration::from_ns(r.ns() - mid_ns), half};
    }
  }
  return best;
}

void convert_to_host(PpsEdge& edge, HostClocks& clocks) {
  if (edge.domain == PpsClockDomain::Realtime) {
    const RealtimeToHost b = bracket_realtime(clocks);
    edge.t_host = HostTime::from_ns(edge.raw_stamp_ns - b.offset.ns());
    edge.conversion_uncertainty = b.uncertainty;
  } else {
    edge.t_host = HostTime::from_ns(edge.raw_stamp_ns);
    edge.conversion_uncertainty = Duration{};
  }
}

}  // namespace trolley::timing
