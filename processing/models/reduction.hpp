#pragma once
// Reduction of the positioning sensor to the track centre line, thesis 5.3.5, (5.19)-(5.22),
// with the attitude of 3.8 (3.34)-(3.37).
//
// Frames: grid g = (E, N, H) (easting, northing, up); body b = (x forward, y left, z up).
//   R_body_to_grid = R_z(-(pi/2 - tau)) R_y(-phi) R_x(-omega)                     (3.34)-(3.37)
// with azimuth tau (from north, clockwise), pitch phi (positive nose-down, phi = -alpha) and roll
// omega (positive right-down), so that a body vector is rotated into the grid.
//   x_c^g = x_p^g + R_body_to_grid (x_c^b - x_p^b)                                 (5.19)
// x_p^b: antenna phase centre / prism in the body frame (boresight calibration 4.9);
// x_c^b: the measured centre line point in the body frame (0, c_y, 0) from (4.49).
// Azimuth and curvature from the trajectory (5.20)-(5.22):
//   tau = atan2(dE/dt, dN/dt)                                                      (5.20)
//   kappa = (dN/dt d2E/dt2 - dE/dt d2N/dt2) / v^3                                  (5.22)
// (5.22) written with the polynomial coefficients a_i (northing) and b_i (easting) of 5.3.3.
// The thesis's (5.21) prints the numerator with the opposite sign; (5.22) and the state model
// (5.49) d tau / dl = kappa agree with the form above: positive curvature turns clockwise (right).
#include <Eigen/Core>

namespace trolley::models {

/// (3.34)-(3.37).
[[nodiscard]] Eigen::Matrix3d R_body_to_grid(double roll_rad, double pitch_rad, double azimuth_rad);

/// (5.19) for one epoch.
[[nodiscard]] Eigen::Vector3d reduce_to_centre_line(const Eigen::Vector3d& sensor_grid_m,
                                                    const Eigen::Matrix3d& R_body_to_grid,
                                                    const Eigen::Vector3d& centre_body_m,
                                                    const Eigen::Vector3d& sensor_body_m);

/// (5.20), rad in (-pi, pi]; NaN when both rates are zero.
[[nodiscard]] double azimuth_from_rates(double dE, double dN);

/// (5.22) from first and second time derivatives of easting and northing; NaN at standstill.
[[nodiscard]] double curvature_from_rates(double dE, double dN, double d2E, double d2N);

/// Columns form of (5.19): sensor positions (n x 3, E N H), roll, pitch, azimuth and centre line
/// offset c_y (body y, m) per epoch, one boresight vector. Returns n x 3 centre line positions.
[[nodiscard]] Eigen::MatrixX3d reduce_to_centre_line(const Eigen::MatrixX3d& sensor_grid_m, const Eigen::VectorXd& roll_rad,
                                                     const Eigen::VectorXd& pitch_rad, const Eigen::VectorXd& azimuth_rad,
                                                     const Eigen::VectorXd& centre_y_m, const Eigen::Vector3d& sensor_body_m);

}  // namespace trolley::models
