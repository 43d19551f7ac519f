#include "processing/products/wave_fit.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <numbers>

namespace trolley::products {

WaveFit fit_wave(std::span<const double> l_m, std::span<const double> y, double wavelength_m) {
  WaveFit f;
  const size_t n = std::min(l_m.size(), y.size());
  if (!(wavelength_m > 0)) return f;
  const double k = 2 * std::numbers::pi / wavelength_m;
  // Chainage relative to the mean: the line's columns stay well conditioned at kilometre chainages.
  double mean = 0;
  size_t m = 0;
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(l_m[i]) && std::isfinite(y[i])) mean += l_m[i], ++m;
  if (m < 8) return f;
  mean /= static_cast<double>(m);
  Eigen::Matrix4d N = Eigen::Matrix4d::Zero();
  Eigen::Vector4d b = Eigen::Vector4d::Zero();
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(l_m[i]) || !std::isfinite(y[i])) continue;
    // sin / cos of the absolute chainage, so the phase refers to l = 0 for every series.
    const Eigen::Vector4d a(1.0, l_m[i] - mean, std::sin(k * l_m[i]), std::cos(k * l_m[i]));
    N += a * a.transpose();
    b += a * y[i];
  }
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(N);
  if (ldlt.info() != Eigen::Success || !(std::abs(ldlt.vectorD().minCoeff()) > 1e-9 * std::abs(ldlt.vectorD().maxCoeff())))
    return f;
  const Eigen::Vector4d c = ldlt.solve(b);
  double r2 = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(l_m[i]) || !std::isfinite(y[i])) continue;
    const double e = y[i] - (c[0] + c[1] * (l_m[i] - mean) + c[2] * std::sin(k * l_m[i]) + c[3] * std::cos(k * l_m[i]));
    r2 += e * e;
  }
  // a sin + b cos = A sin(k l + phi) with A = hypot(a, b), phi = atan2(b, a).
  f.amplitude = std::hypot(c[2], c[3]);
  f.phase_rad = std::atan2(c[3], c[2]);
  f.rms_residual = std::sqrt(r2 / static_cast<double>(m));
  f.samples = m;
  return f;
}

double chainage_lag_m(const WaveFit& processed, const WaveFit& truth, double wavelength_m) {
  // processed(l) = truth(l - d)  <=>  phi_p = phi_t - k d.
  double dphi = std::remainder(truth.phase_rad - processed.phase_rad, 2 * std::numbers::pi);
  if (dphi <= -std::numbers::pi) dphi += 2 * std::numbers::pi;
  return dphi / (2 * std::numbers::pi) * wavelength_m;
}

}  // namespace trolley::products
