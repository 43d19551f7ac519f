#pragma once
// Inclinometer models, thesis 4.4: collimation (4.3)-(4.5), response time (4.36), nuisance
// accelerations (4.31), inclinations -> roll and pitch (4.41)-(4.42).
//
// Sign conventions (thesis 3.8, (3.34)-(3.37); calibration.toml):
//   alpha  longitudinal inclination (gradient), rad, positive nose-up (uphill in body x).
//   beta   transversal inclination, rad, positive right-down (left side up, as in a right curve).
//   roll omega and pitch phi as in (3.34): right curves and declines give positive roll / pitch,
//   so phi = -alpha (4.42).
// An inclination sensor reads the specific force: a forward acceleration a_x of the trolley tilts
// the pendulum as an uphill slope would, so the reading is alpha_true + a_x / g (and beta_true +
// a_y / g for an acceleration towards body y, i.e. to the left). (4.31) nu = nu_0 - a/g removes it.
// (The thesis states (4.31) in its own sensor's sign and remarks that "positive accelerations
// pretend an apparent decline"; in the nose-up-positive convention used here they pretend a climb.)
#include <Eigen/Core>

namespace trolley::models {

/// Standard gravity, m/s^2, used for (4.31) (the local value differs by < 0.3 %, i.e. < 0.03 mrad
/// on a 0.01 m/s^2 nuisance acceleration).
inline constexpr double kGravity_m_s2 = 9.80665;

/// Collimation of the two-axis sensor (4.3)-(4.5): the sensor frame is pivoted by delta about the
/// vertical and its axes are sheared to the angle epsilon (pi/2 = orthogonal).
struct Collimation {
  double delta_rad = 0.0;
  double epsilon_rad = 1.5707963267948966;
};

struct Inclinations {
  double alpha_rad = 0.0;  ///< longitudinal
  double beta_rad = 0.0;   ///< transversal
};

/// (4.5): body-frame inclinations from the measured (pivoted, sheared) ones.
[[nodiscard]] Inclinations collimate(const Inclinations& measured, const Collimation& c);

/// (4.5) over columns (in place).
void collimate(Eigen::VectorXd& alpha_rad, Eigen::VectorXd& beta_rad, const Collimation& c);

/// (4.36): undelayed inclination alpha(tau) = alpha_delayed(tau) + d alpha/dt * T_R, where the rate
/// comes from a derivative filter (filters::poly_fir_apply with Derivative::First). Columns of one
/// length; NaN propagates.
[[nodiscard]] Eigen::VectorXd response_time_correct(const Eigen::VectorXd& inclination_rad,
                                                    const Eigen::VectorXd& rate_rad_s, double response_time_s);

/// (4.31): undisturbed inclination nu = nu_0 - a / g, with a the nuisance acceleration along the
/// sensor axis (m/s^2; for the gradient the tangential acceleration, i.e. the second time
/// derivative of the odometer path; for the cant the lateral one, +y = left).
[[nodiscard]] Eigen::VectorXd nuisance_correct(const Eigen::VectorXd& inclination_rad,
                                               const Eigen::VectorXd& acceleration_m_s2,
                                               double gravity_m_s2 = kGravity_m_s2);

/// Lateral (centripetal) acceleration towards body +y (left) on a curve of curvature kappa
/// (1/m, positive for right curves as in (5.49)) at speed v: a_y = -v^2 kappa. The thesis
/// neglects it for the cant (5.3.2: "marginal"); it is given for callers that do not.
[[nodiscard]] double centripetal_left_m_s2(double speed_m_s, double curvature_per_m);

struct Attitude {
  double roll_rad = 0.0;   ///< omega, positive right-down (4.41)
  double pitch_rad = 0.0;  ///< phi, positive nose-down (4.42)
};

/// (4.41)-(4.42): tan omega = sin beta / sqrt(1 - sin^2 alpha - sin^2 beta), phi = -alpha.
/// Returns NaN roll when sin^2 alpha + sin^2 beta >= 1 (impossible inclinations).
[[nodiscard]] Attitude attitude_from_inclinations(double alpha_rad, double beta_rad);

/// Cant on a base (mm): the height difference of the running circles, base * sin(beta)
/// (Table 4-4: 15 deg -> 388.2 mm on 1500 mm).
[[nodiscard]] inline double cant_mm(double beta_rad, double base_mm = 1500.0);

}  // namespace trolley::models

#include <cmath>
inline double trolley::models::cant_mm(double beta_rad, double base_mm) { return base_mm * std::sin(beta_rad); }
