#pragma once
// Stage "pass preparation" of process_run: everything one pass's filter needs that does not
// depend on a filter result — the moving span of the pass, its ADC samples filtered (5.5)-(5.16),
// undelayed (4.36) and nuisance corrected (4.31), the odometer at the ADC instants (5.3.4), the
// wheels' curvature, the pass's GPS fixes with their heights, and the merged epoch list.
#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "processing/calibration/calibration.hpp"
#include "processing/filters/polyfir.hpp"
#include "processing/filters/sync.hpp"
#include "processing/models/gps.hpp"
#include "processing/models/odometer.hpp"
#include "processing/pipeline/config.hpp"
#include "processing/pipeline/stages/gps_fixes.hpp"
#include "processing/pipeline/stages/odometer_track.hpp"
#include "processing/pipeline/stages/reconstruction.hpp"
#include "processing/pipeline/stages/timed_inputs.hpp"

namespace trolley::pipeline {

/// Everything known at the ADC sample instants of one pass (motion frame unless noted).
struct PassAdc {
  std::vector<size_t> idx;   ///< indices into the timed ADC rows (Reconstruction's columns)
  Eigen::VectorXd u;         ///< s since t0
  Eigen::VectorXd beta_body;   ///< filtered, response-time corrected, collimated (rad)
  Eigen::VectorXd alpha_body;  ///< same, nuisance corrected (rad)
  Eigen::VectorXd gauge_m, centre_y_m;
  Eigen::VectorXd distance_m;  ///< odometer distance travelled in the pass (>= 0)
  Eigen::VectorXd path_m;      ///< signed odometer path (chainage direction) from the run start
  Eigen::VectorXd accel_x_m_s2;  ///< d2 path / dt2 (body x)
  Eigen::VectorXd speed_m_s;     ///< |d path / dt|
  Eigen::VectorXd kappa_odo;     ///< the wheels' plan curvature, direction of motion, bias included (1/m)
  std::vector<uint8_t> valid_beta, valid_alpha, valid_gauge;
  std::vector<uint8_t> clip;     ///< 1 = at least clip_m inside the pass (per ADC sample)
  double sigma_beta_rad = 0;     ///< sigma of the cant observation beta_body (cant_observation_sigma)
};

/// The sigma of the cant observation beta_body: filter.sigma_cant_rad when set (> 0), else the
/// cross inclinometer's white noise estimated from the pass's raw readings `beta_raw` (valid where
/// `ok`) and carried through the value filter `val` and the (4.36) correction with the rate filter
/// `d1` (noise gain of a + T_R / dt b, filters/noise.hpp), floored at filter.sigma_cant_floor_rad.
/// Table 6-2's a-priori 1 mrad is 50 times the noise of the simulated sensor (20 urad) and, against
/// Table 6-3's process noise, made the smoother a low pass that kept 17 % of a 5 m cant wave
/// (tools/bench/track_response; docs/processing-guide.md).
[[nodiscard]] double cant_observation_sigma(const ProcessingConfig& cfg, const Eigen::VectorXd& beta_raw,
                                            const std::vector<uint8_t>& ok, const filters::PolyFirSpec& val,
                                            const filters::PolyFirSpec& d1, double dt, double response_time_s);

/// One epoch of the filter: an ADC sample or a GPS fix, in time order.
struct Slot {
  double u;        ///< s since t0
  bool is_gps;
  Eigen::Index k;  ///< index into PassAdc's columns or into PreparedPass::gsel
};

struct PreparedPass {
  int number = 0;         ///< 1-based, counting every pass of the run
  GpsTime t0;             ///< origin of the u abscissae (TimedInputs::t0)
  double dir = 1.0;       ///< +1 along the chainage, -1 against
  models::Pass pass;
  double ua = 0.0, ub = 0.0;  ///< filtered span (s since t0)
  PassAdc A;
  Eigen::Index stride = 1;    ///< ADC samples per curvature_stride_s
  filters::SyncPolyParams sp;
  std::vector<size_t> gsel;   ///< indices into GpsFixes::fixes of the fixes inside the span
  Eigen::VectorXd u_g;        ///< their times (s since t0)
  Eigen::VectorXd sensor_H;   ///< their antenna heights, orthometric (NaN: not usable)
  size_t geoid_outside = 0;   ///< fixes beyond the geoid control points
  std::vector<Slot> slots;    ///< ADC and GPS epochs merged by time
  std::vector<size_t> gps_slot;  ///< slot of each GPS fix of gsel
  bool pps_grid = false;      ///< ADC samples on the PPS grid: synchronisation by (5.18)
  const char* sync_method() const;
};

/// Prepares `pass` (the `number`-th of the run). False when the pass has fewer than
/// cfg.min_pass_adc_samples ADC samples (it is skipped).
bool prepare_pass(const models::Pass& pass, int number, const TimedInputs& in, const Reconstruction& rec,
                  const OdometerTrack& odo, const GpsFixes& gps, const models::GeoidAlongTrack& geoid_points,
                  const calibration::Calibration& cal, const ProcessingConfig& cfg, PreparedPass& out);

}  // namespace trolley::pipeline
