#pragma once
// Synchronisation of sensor channels to the filter (GPS) epochs, thesis 5.3.4, (5.18).
//
// Two cases, as in the thesis:
//  1. PPS disciplined the ADC: ADC samples are equidistant and GPS epochs fall on ADC sample
//     instants. The channel is resampled by the symmetric smoothing convolution z = alpha * y
//     (5.18) evaluated at the sample that coincides with each epoch (sync_convolve).
//  2. No PPS: epochs fall anywhere between samples. A local polynomial (default cubic, "third
//     order polynomials are used") is fitted to the nearest samples on each side, on abscissae
//     centred on the epoch and scaled by the window span, and evaluated at the epoch
//     (sync_local_poly). This also yields rates (first derivative) at the epochs.
//
// Abscissae are seconds relative to one origin (filters::seconds_since). Nothing is
// extrapolated: an epoch outside the samples' span, or one whose nearest sample is too far away,
// gets NaN.
#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <span>

#include "processing/filters/polyfir.hpp"

namespace trolley::filters {

struct SyncConvolveParams {
  PolyFirSpec filter{2, 3, Derivative::Value};  ///< the symmetric smoothing filter alpha of (5.18)
  double match_tolerance_s = 1e-3;              ///< max |t_sample - t_epoch| for "coincides"
};

/// Case 1: t_samples equidistant (sample interval dt_s), y the channel, t_epochs the GPS epochs
/// (all in seconds from one origin). The convolution uses poly_fir_apply (edges shifted, labelled
/// samples left out via `valid`). NaN for epochs with no coinciding sample.
[[nodiscard]] Eigen::VectorXd sync_convolve(const Eigen::VectorXd& t_samples, const Eigen::VectorXd& y,
                                            const Eigen::VectorXd& t_epochs, const SyncConvolveParams& params,
                                            std::span<const uint8_t> valid = {});

struct SyncPolyParams {
  int order = 3;             ///< polynomial order (thesis: 3)
  int samples_per_side = 3;  ///< samples taken before and after each epoch (>= (order + 1) / 2)
  double max_gap_s = 1.0;    ///< an epoch farther than this from its nearest valid sample gets NaN
  Derivative derivative = Derivative::Value;
};

/// Case 2: t_samples non-decreasing, arbitrary spacing. NaN outside [t_first, t_last], at gaps,
/// or with too few valid samples.
[[nodiscard]] Eigen::VectorXd sync_local_poly(const Eigen::VectorXd& t_samples, const Eigen::VectorXd& y,
                                              const Eigen::VectorXd& t_epochs, const SyncPolyParams& params,
                                              std::span<const uint8_t> valid = {});

/// Which case of 5.3.4 applies: true when the samples are equidistant (every |t_i - (t_0 + i dt)|
/// <= grid_tolerance * dt, dt their mean interval) and every epoch inside their span coincides
/// with a sample within match_tolerance_s -- an ADC triggered by the PPS pulse. A polled ADC
/// (host-timed Modbus reads) jitters by milliseconds and is not on the grid.
[[nodiscard]] inline bool samples_on_epoch_grid(const Eigen::VectorXd& t_samples, const Eigen::VectorXd& t_epochs,
                                                double match_tolerance_s, double grid_tolerance = 0.01) {
  const Eigen::Index n = t_samples.size();
  if (n < 2) return false;
  const double t0 = t_samples(0), dt = (t_samples(n - 1) - t0) / static_cast<double>(n - 1);
  if (!(dt > 0.0)) return false;
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(std::abs(t_samples(i) - (t0 + static_cast<double>(i) * dt)) <= grid_tolerance * dt)) return false;
  for (Eigen::Index e = 0; e < t_epochs.size(); ++e) {
    const double te = t_epochs(e);
    if (!(te >= t0 && te <= t_samples(n - 1))) continue;
    const double k = std::round((te - t0) / dt);
    if (!(std::abs(t_samples(static_cast<Eigen::Index>(k)) - te) <= match_tolerance_s)) return false;
  }
  return true;
}

}  // namespace trolley::filters
