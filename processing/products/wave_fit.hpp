#pragma once
// The amplitude and phase of a sinusoid of known wavelength in a series over chainage: the
// measure of a product's transfer function (tools/bench/track_response, the short-wavelength
// tests). A least-squares fit y(l) = c0 + c1 l + a sin(k l) + b cos(k l), k = 2 pi / wavelength;
// the line absorbs an offset and a slow trend (a design cant ramp, a gradient) so that only the
// wave is compared.
#include <cstddef>
#include <span>

namespace trolley::products {

/// One fitted wave. amplitude >= 0 in the unit of y; phase_rad of y = amplitude sin(k l + phase).
struct WaveFit {
  double amplitude = 0;
  double phase_rad = 0;
  double rms_residual = 0;  ///< of y minus the fitted model, unit of y
  size_t samples = 0;       ///< finite (l, y) pairs used; 0 = no fit
};

/// Fits the wave of `wavelength_m` to the finite pairs (l[i], y[i]). Returns samples = 0 when
/// fewer than 8 finite pairs or the normal equations are singular (the samples span less than
/// about half a wavelength).
[[nodiscard]] WaveFit fit_wave(std::span<const double> l_m, std::span<const double> y, double wavelength_m);

/// Chainage lag of `processed` behind `truth` in metres, from their phases: positive when the
/// processed wave appears at larger chainage than the true one. In (-wavelength/2, wavelength/2].
[[nodiscard]] double chainage_lag_m(const WaveFit& processed, const WaveFit& truth, double wavelength_m);

}  // namespace trolley::products
