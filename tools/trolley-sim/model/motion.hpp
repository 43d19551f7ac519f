#pragma once
// Trolley motion along the chainage: stops and walks (trapezoidal speed with the operator's
// step oscillation superposed while cruising), forward and backward. A walk's cruise phase is
// stretched to a whole number of step periods so the oscillation integrates to zero and the
// walk ends exactly at its target chainage with continuous speed.
#include <string>
#include <vector>

#include "tools/trolley-sim/model/scenario.hpp"

namespace trolley::sim {

struct MotionState {
  double chainage_m = 0;
  double velocity_m_s = 0;   ///< d(chainage)/dt, negative when moving backward
  double accel_m_s2 = 0;     ///< d(velocity)/dt
};

class MotionProfile {
 public:
  /// Builds the phase list; returns false with `error` on an impossible segment.
  bool build(const Motion& m, std::string& error);
  /// State at `t_s` seconds after the scenario start (clamped to [0, duration]).
  MotionState at(double t_s) const;
  double duration_s() const { return phases_.empty() ? 0.0 : phases_.back().t1; }
  double min_chainage() const { return min_s_; }
  double max_chainage() const { return max_s_; }

 private:
  struct Phase {
    double t0, t1;     ///< seconds
    double s0;         ///< chainage at t0
    double dir;        ///< +1 / -1
    double v0, acc;    ///< speed magnitude at t0, constant acceleration magnitude (signed)
    double osc_amp;    ///< step oscillation amplitude (cruise phases), m/s
    double osc_w;      ///< rad/s
  };
  std::vector<Phase> phases_;
  double min_s_ = 0, max_s_ = 0;
};

}  // namespace trolley::sim
