#pragma once
// The noise of a sensor series from its own samples, and its propagation through the polynomial
// FIR filters of polyfir.hpp: the observation sigma a Kalman filter needs for a pre-filtered
// reading (thesis 6.2.2 takes it a priori from Table 6-2; a sensor better than that table is then
// over-smoothed, see docs/processing-guide.md, "Track parameters at short wavelengths").
#include <Eigen/Core>
#include <cstdint>
#include <span>

#include "processing/filters/polyfir.hpp"

namespace trolley::filters {

/// Robust standard deviation of the white noise of an equidistant series: the residuals of x to
/// the least-squares value filter `value_spec` (centred windows only) are scaled by
/// 1.4826 * MAD (the normal distribution's factor) and by 1 / sqrt(1 - alpha_0), since a
/// least-squares smoother's residual keeps the share 1 - alpha_0 of a white input's variance
/// (sum alpha_k^2 = alpha_0 for a projection). The signal must be smooth over the window (at 50 Hz
/// a track's cant is); spikes (welds, blunders) do not move a median. Samples with valid[i] == 0
/// or NaN, and windows containing one, are left out. NaN with fewer than 20 usable residuals.
/// Noise that the sensor itself low-passes before sampling is under-estimated (it is not white
/// at the sample rate); the caller floors the result.
[[nodiscard]] double white_noise_sigma(const Eigen::VectorXd& x, std::span<const uint8_t> valid,
                                       const PolyFirSpec& value_spec);

/// Noise gain sum_k (a_k + c b_k)^2 of the sum of two centred FIR filters of possibly different
/// widths (odd lengths, aligned on their centre samples): the variance of that combination's
/// output relative to one white input sample's. E.g. (4.36)'s corrected inclination: a = the
/// value filter, b = the first-derivative filter per sample, c = T_R / dt.
[[nodiscard]] double combined_noise_gain(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double c);

}  // namespace trolley::filters
