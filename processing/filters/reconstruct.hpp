#pragma once
// Reconstruction of analogue sensor signals, thesis 4.3, equations (4.1)-(4.2).
//
// The ADC does not measure sensor voltages alone but together with the box's reference source
// and ground, so that drifts of the supply cancel: the carrier is the dimensionless ratio
//   y_s = (U_y - U_gnd) / (U_ref - U_gnd)                                          (4.2)
// and the sensor signal is its linear characteristic curve
//   y = gamma * y_s + y_0                                                          (4.1)
// with gain gamma (unit of y per unit y_s) and offset y_0 (unit of y) from the calibration
// (calibration.toml: `gain_*`, `offset_*`).
#include <Eigen/Core>

namespace trolley::filters {

/// Linear characteristic curve (4.1). `gain` carries the unit of the sensor signal (rad, deg C,
/// ...) per unit of the dimensionless carrier; `offset` is the signal at y_s = 0.
struct LinearCharacteristic {
  double gain = 1.0;
  double offset = 0.0;
  [[nodiscard]] double apply(double y_s) const { return gain * y_s + offset; }
};

/// (4.2) for one sample. Returns NaN when U_ref - U_gnd is not a positive finite span (reference
/// source missing or shorted) or when any voltage is NaN: such samples cannot be reconstructed
/// and must be labelled, never guessed.
[[nodiscard]] double ratiometric(double u_v, double u_gnd_v, double u_ref_v);

/// (4.2) per sample over whole columns (all of one length; volts). NaN as for the scalar form.
[[nodiscard]] Eigen::VectorXd ratiometric(const Eigen::VectorXd& u_v, const Eigen::VectorXd& u_gnd_v,
                                          const Eigen::VectorXd& u_ref_v);

/// (4.2) then (4.1): the reconstructed sensor signal per sample (NaN where (4.2) is undefined).
[[nodiscard]] Eigen::VectorXd reconstruct(const Eigen::VectorXd& u_v, const Eigen::VectorXd& u_gnd_v,
                                          const Eigen::VectorXd& u_ref_v, const LinearCharacteristic& curve);

}  // namespace trolley::filters
