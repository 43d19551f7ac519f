#pragma once
// Odometer path (4.55), run direction and border clipping (5.3.2), pass splitting at reversals.
//
// Each wheel counts quadrature edges moving forward and backward (daq/log WheelCounts); its path
// is 2 pi r / counts_per_rev * (forward - backward). (4.55) averages the two wheels, which refers
// the chainage to the track centre line; both wheel paths are kept beside the average (their
// difference shows slip and curvature: on a curve of radius R the outer wheel runs g/R longer).
//   l = 2 pi r / 8000 * (N_left + N_right) / 2 + l_0                              (4.55)
// Run direction (5.3.2): l_0 < l_{n-1} -> in chainage direction, otherwise against it.
// Border clipping (5.3.2): a user-defined path length at both ends of a pass is marked unusable
// (nuisance accelerations of starting and stopping).
// Passes: a recording in which the trolley stops and reverses is split at every reversal into
// passes, each to be filtered on its own. A reversal is a turn of the path's direction confirmed
// by `min_pass_m` of travel the other way (hysteresis against jitter while standing).
#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace trolley::models {

struct OdometerGeometry {
  double counts_per_rev = 8000.0;     ///< 2000 pulses x 4 quadrature edges (4.6.1)
  double wheel_radius_left_m = 0.0625;
  double wheel_radius_right_m = 0.0625;
};

struct OdometerPath {
  Eigen::VectorXd left_m;    ///< path of the left wheel since the first sample
  Eigen::VectorXd right_m;   ///< path of the right wheel
  Eigen::VectorXd centre_m;  ///< (4.55): mean of both, plus l_0
};

/// (4.55) from net counts (forward - backward) per wheel and sample. Counts are taken relative to
/// the first sample, l_0 is added to the centre path.
[[nodiscard]] OdometerPath odometer_path(const Eigen::VectorXd& net_counts_left, const Eigen::VectorXd& net_counts_right,
                                         const OdometerGeometry& g, double l0_m = 0.0);

enum class RunDirection : int8_t { Against = -1, Standstill = 0, Along = 1 };

/// (5.3.2): direction from the first and last path value.
[[nodiscard]] RunDirection run_direction(const Eigen::VectorXd& path_m);

/// One pass: samples [first, last] (inclusive) with one direction of travel.
struct Pass {
  std::size_t first = 0;
  std::size_t last = 0;
  RunDirection direction = RunDirection::Standstill;
  double start_m = 0.0;  ///< path at `first`
  double end_m = 0.0;    ///< path at `last`
};

struct PassParams {
  double min_pass_m = 0.5;  ///< travel that confirms a new direction (and shortest pass kept)
};

/// Splits the (centre) path at reversals. The reversal sample (the turning point, where the path
/// is extremal) ends one pass and starts the next. Passes shorter than min_pass_m are dropped.
/// A path that never moves min_pass_m gives no pass.
[[nodiscard]] std::vector<Pass> split_passes(const Eigen::VectorXd& path_m, const PassParams& params = {});

/// (5.3.2) border clipping: 1 for samples of [first, last] whose path is at least clip_m from
/// both the pass's start and its end value, 0 otherwise (also 0 outside the pass). Length = path.
[[nodiscard]] std::vector<uint8_t> clip_borders(const Eigen::VectorXd& path_m, const Pass& pass, double clip_m);

}  // namespace trolley::models
