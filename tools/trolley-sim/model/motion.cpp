#include "tools/trolley-sim/model/motion.hpp"

#include <algorithm>
#include <cmath>

namespace trolley::sim {

bool MotionProfile::build(const Motion& m, std::string& error) {
  phases_.clear();
  double t = 0, s = m.start_chainage_m;
  min_s_ = max_s_ = s;
  const double a = m.accel_m_s2;
  if (!(a > 0)) {
    error = "motion.accel_m_s2: must be > 0";
    return false;
  }
  for (size_t i = 0; i < m.segments.size(); ++i) {
    const MotionSegment& seg = m.segments[i];
    if (seg.kind == MotionSegment::Stop) {
      if (!(seg.duration_s >= 0)) {
        error = "motion.segments[" + std::to_string(i) + "].duration_s: must be >= 0";
        return false;
      }
      phases_.push_back({t, t + seg.duration_s, s, 1.0, 0.0, 0.0, 0.0, 0.0});
      t += seg.duration_s;
      continue;
    }
    const double D = std::fabs(seg.to_chainage_m - s);
    const double dir = seg.to_chainage_m >= s ? 1.0 : -1.0;
    if (!(seg.speed_m_s > 0)) {
      error = "motion.segments[" + std::to_string(i) + "].speed_m_s: must be > 0";
      return false;
    }
    if (D <= 0) continue;
    double v = std::min(seg.speed_m_s, std::sqrt(D * a));
    double tc = (D - v * v / a) / v;
    double amp = 0, w = 2 * M_PI * m.step_frequency_hz;
    if (m.step_frequency_hz > 0 && m.step_amplitude_m_s > 0 && tc * m.step_frequency_hz >= 1.0) {
      // Whole number of step periods; solve v^2/a + v*tc = D for the adjusted cruise speed.
      tc = std::round(tc * m.step_frequency_hz) / m.step_frequency_hz;
      v = (-tc + std::sqrt(tc * tc + 4.0 * D / a)) / (2.0 / a);
      amp = std::min(m.step_amplitude_m_s, 0.5 * v);
    } else {
      tc = std::max(0.0, tc);
    }
    const double ta = v / a;
    phases_.push_back({t, t + ta, s, dir, 0.0, a, 0.0, 0.0});
    s += dir * 0.5 * v * ta;
    t += ta;
    phases_.push_back({t, t + tc, s, dir, v, 0.0, amp, w});
    s += dir * v * tc;
    t += tc;
    phases_.push_back({t, t + ta, s, dir, v, -a, 0.0, 0.0});
    s += dir * 0.5 * v * ta;
    t += ta;
    s = seg.to_chainage_m;  // remove rounding drift
    min_s_ = std::min(min_s_, s);
    max_s_ = std::max(max_s_, s);
  }
  if (phases_.empty()) phases_.push_back({0, 0, s, 1.0, 0, 0, 0, 0});
  return true;
}

MotionState MotionProfile::at(double t_s) const {
  t_s = std::clamp(t_s, 0.0, duration_s());
  auto it = std::upper_bound(phases_.begin(), phases_.end(), t_s,
                             [](double v, const Phase& p) { return v < p.t1; });
  if (it == phases_.end()) --it;
  const Phase& p = *it;
  const double tau = t_s - p.t0;
  double dist = p.v0 * tau + 0.5 * p.acc * tau * tau;
  double speed = p.v0 + p.acc * tau;
  double acc = p.acc;
  if (p.osc_amp > 0) {
    dist += p.osc_amp / p.osc_w * (1.0 - std::cos(p.osc_w * tau));
    speed += p.osc_amp * std::sin(p.osc_w * tau);
    acc += p.osc_amp * p.osc_w * std::cos(p.osc_w * tau);
  }
  return {p.s0 + p.dir * dist, p.dir * speed, p.dir * acc};
}

}  // namespace trolley::sim
