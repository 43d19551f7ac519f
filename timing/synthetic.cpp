#include "timing/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace trolley::timing {

GpsTime SyntheticRun::truth(HostTime t) const {
  if (!second_host_ns.empty()) {
    auto it = std::upper_bound(second_host_ns.begin(), second_host_ns.end(), t.ns());
    size_t k = it == second_host_ns.begin() ? 0 : static_cast<size_t>(it - second_host_ns.begin()) - 1;
    const double dt = static_cast<double>(t.ns() - second_host_ns[k]);
    return cfg.gps0 + Duration::from_s(static_cast<int64_t>(k)) +
           Duration::from_ns(std::llround(dt / (1.0 + second_drift[k])));
  }
  const double d = cfg.drift_ppm * 1e-6;
  const int64_t dt = t.ns() - cfg.host0.ns();
  return cfg.gps0 + Duration::from_ns(dt - std::llround(static_cast<double>(dt) * d / (1.0 + d)));
}

HostTime SyntheticRun::host_of(GpsTime g) const {
  if (!second_host_ns.empty()) {
    const int64_t dg = g.ns() - cfg.gps0.ns();
    int64_t k = dg >= 0 ? dg / 1000000000 : 0;
    if (k >= static_cast<int64_t>(second_host_ns.size())) k = static_cast<int64_t>(second_host_ns.size()) - 1;
    const auto uk = static_cast<size_t>(k);
    const double rest = static_cast<double>(dg - k * 1000000000);
    return HostTime::from_ns(second_host_ns[uk] + std::llround(rest * (1.0 + second_drift[uk])));
  }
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
  if (cfg.drift_wander_ppm > 0) {
    // Separate random stream, so the pulse/message draws below are the same as without wander.
    std::mt19937_64 wrng(cfg.seed ^ 0x9e3779b97f4a7c15ULL);
    std::normal_distribution<double> step(0.0, cfg.drift_wander_ppm * 1e-6);
    double d = cfg.drift_ppm * 1e-6;
    int64_t h = cfg.host0.ns();
    for (int64_t k = 0; k <= seconds + 2; ++k) {
      run.second_host_ns.push_back(h);
      run.second_drift.push_back(d);
      h += std::llround(1e9 * (1.0 + d));
      d += step(wrng);
    }
  }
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
