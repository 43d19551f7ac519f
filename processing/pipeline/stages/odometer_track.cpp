#include "processing/pipeline/stages/odometer_track.hpp"

#include <algorithm>
#include <cmath>

#include "processing/filters/polyfir.hpp"
#include "processing/numeric/numeric.hpp"

namespace trolley::pipeline {

bool odometer_track(const OdometerColumns& odo, const std::vector<size_t>& rows, const Eigen::VectorXd& u_odo,
                    const calibration::Calibration& cal, const ProcessingConfig& cfg, OdometerTrack& out, std::string& error) {
  const Eigen::Index no = static_cast<Eigen::Index>(rows.size());
  Eigen::VectorXd net_l(no), net_r(no);
  for (Eigen::Index i = 0; i < no; ++i) {
    net_l[i] = static_cast<double>(odo.left[rows[static_cast<size_t>(i)]].net());
    net_r[i] = static_cast<double>(odo.right[rows[static_cast<size_t>(i)]].net());
  }
  out.path = models::odometer_path(net_l, net_r,
                                   models::OdometerGeometry{static_cast<double>(cal.counts_per_rev),
                                                            cal.wheel_radius_left_m, cal.wheel_radius_right_m});
  out.passes = models::split_passes(out.path.centre_m, cfg.passes);
  if (out.passes.empty()) return error = "the trolley never moved more than passes.min_pass_m: no pass to process", false;
  // Derivatives of the odometer path in time by local cubics. The window must pass the operator's
  // pushing rhythm (about 1 Hz, +-0.05 m/s: +-0.3 m/s^2, i.e. +-30 mrad on the long inclinometer
  // through (4.31)): a cubic over +-0.1 s keeps > 98 % of a 1 Hz acceleration, whereas one over a
  // full period (+-0.5 s) keeps about a third, leaving ~14 mrad RMS in the gradient readings that
  // the gate then clips one-sidedly (a biased alpha0 in each filter direction). The counts'
  // resolution (2 pi r / counts_per_rev = 0.05 mm) adds < 0.01 m/s^2 at that width. At least 5
  // samples (cubic + 1 redundant) are kept in the window at any odometer rate.
  const double odo_step_s = numeric::median_step(u_odo);
  const double odo_half_window_s = std::max(0.1, 2.2 * (std::isfinite(odo_step_s) ? odo_step_s : 0.05));
  out.speed_m_s = filters::local_poly_filter(u_odo, out.path.centre_m, odo_half_window_s, 3, filters::Derivative::First);
  out.accel_m_s2 = filters::local_poly_filter(u_odo, out.path.centre_m, odo_half_window_s, 3, filters::Derivative::Second);
  return true;
}

}  // namespace trolley::pipeline
