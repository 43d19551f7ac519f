#include "timing/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace trolley::timing {

GpsTime SyntheticRun::truth(HostTime t) const {
  const double d = cfg.drift_ppm * 1e-6;
  const int64_t dt = t.ns() - cfg.host0.ns();
  return cfg.gps0 + Duration::from_ns(dt - std::llround(static_cast<double>(dt) * d / (1.0 + d)));
}

HostTime SyntheticRun::host_of(GpsTime g) const {
  const double d = cfg.drift_ppm * 1e-6;
  const int64_t dg = g.ns() - cfg.gps0.ns();
  return cfg.host0 + Duration::from_ns(dg + std::llround(static_cast<double>(dg) * d));
}

SyntheticRun make_synthetic_run(const SyntheticConfig& cfg) {
  SyntheticRun run;
  run.cfg = cfg;
  std::mt19937_64 rng(cfg.seed);
  std::normal_distribution<double> jitter(0.0, static_cast<double>(cfg.jitter_sigma.ns()));
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const int64_t seconds = cfg.duration.ns() / 1000000000;
  uint64_t seq = 0;
  for (int64_t k = 0; k <= seconds; ++k) {
    const GpsTime g = cfg.gps0 + Duration::from_s(k);
    const HostTime h = run.host_of(g);
    ++seq;  // the source counts every edge it sees; missing ones leave gaps
    const bool in_outage = Duration::from_s(k) >= cfg.outage_start &&
                           Duration::from_s(k) < cfg.outage_start + cfg.outage_length;
    const bool missed = u01(rng) < cfg.missed_fraction;
    const bool outlier = u01(rng) < cfg.outlier_fraction;
    const double spike = static_cast<double>(cfg.outlier_min.ns()) +
                         u01(rng) * static_cast<double>((cfg.outlier_max - cfg.outlier_min).ns());
    const double j = jitter(rng);
    const double delay = static_cast<double>(cfg.msg_delay_min.ns()) +
                         u01(rng) * static_cast<double>((cfg.msg_delay_max - cfg.msg_delay_min).ns());
    if (!in_outage && !missed) {
      SyntheticEvent e;
      e.kind = SyntheticEvent::Pulse;
      e.t = h + Duration::from_ns(std::llround(j + (outlier ? spike : 0.0)));
      e.outlier = outlier;
      e.edge.source_sequence = seq;
      e.edge.assert_edge = true;
      e.edge.domain = PpsClockDomain::Monotonic;
      e.edge.raw_stamp_ns = e.t.ns();
      e.edge.t_host = e.t;
      run.events.push_back(e);
    }
    SyntheticEvent m;
    m.kind = SyntheticEvent::Message;
    m.t = h + Duration::from_ns(std::llround(delay));
    m.message = {m.t, g, TimeMessageKind::Rmc};
    run.events.push_back(m);
  }
  const HostTime end = run.host_of(cfg.gps0 + Duration::from_s(seconds));
  for (HostTime t = cfg.host0 + cfg.record_interval / 3; t < end; t += cfg.record_interval) {
    SyntheticEvent r;
    r.kind = SyntheticEvent::Record;
    r.t = t;
    run.events.push_back(r);
  }
  std::stable_sort(run.events.begin(), run.events.end(),
                   [](const SyntheticEvent& a, const SyntheticEvent& b) { return a.t < b.t; });
  return run;
}

}  // namespace trolley::timing
