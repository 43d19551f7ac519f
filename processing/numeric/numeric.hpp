#pragma once
// Numeric helpers shared by processing/ (tests: tests/unit/numeric). Each was a private copy in
// one module before; behaviour is kept to the bit, so two angle wrappings with different
// conventions (and different rounding) both live here under distinct names.
#include <Eigen/Core>

#include <cmath>
#include <numbers>
#include <vector>

namespace trolley::numeric {

/// pi as a double (std::numbers::pi, the same double as the literal 3.14159265358979323846).
inline constexpr double kPi = std::numbers::pi;

/// a wrapped to (-pi, pi] by std::remainder (exact: no rounding of a + pi); non-finite values
/// pass through. Not a subtraction loop: a diverged azimuth (1e6 rad) costs no more than 0.1.
inline double wrap_pi_remainder(double a) {
  if (!std::isfinite(a)) return a;
  a = std::remainder(a, 2 * kPi);  // [-pi, pi]
  return a <= -kPi ? a + 2 * kPi : a;
}

/// a wrapped to [-pi, pi) as fmod(a + pi, 2 pi) - pi (the estimation's convention: rounds at
/// a + pi, so wrap_pi_fmod(x) may differ from wrap_pi_remainder(x) in the last bits; -pi maps
/// to -pi, pi to -pi). NaN for non-finite a.
inline double wrap_pi_fmod(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

/// Median of the first differences u[i] - u[i-1] (the sampling step of a time axis); NaN for
/// fewer than 2 samples. For an even number of differences the upper median.
double median_step(const Eigen::VectorXd& u);

/// Running median of x over +-half_window of the non-decreasing abscissa u, robust to stretches
/// of outliers shorter than the half window: x is averaged in 1-unit bins of u first, the median
/// is taken over the bin means within +-round(half_window) bins and interpolated linearly (bin
/// centres) back to the samples. NaN where no bin has data, and everywhere when u spans 1e7
/// units or more (a diverged abscissa gives no median rather than bad_alloc).
Eigen::VectorXd running_median(const Eigen::VectorXd& u, const Eigen::VectorXd& x, double half_window);

/// Linear interpolation of y(u) at x (u increasing); NaN outside [u.front(), u.back()].
double interp(const std::vector<double>& u, const std::vector<double>& y, double x);

/// A std::vector<double> as an Eigen vector (a copy).
Eigen::VectorXd to_vec(const std::vector<double>& v);

}  // namespace trolley::numeric
