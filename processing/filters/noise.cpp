#include "processing/filters/noise.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace trolley::filters {

double white_noise_sigma(const Eigen::VectorXd& x, std::span<const uint8_t> valid, const PolyFirSpec& value_spec) {
  const Eigen::VectorXd a = poly_fir_coefficients(value_spec);
  const Eigen::Index n = x.size(), m = value_spec.half_width;
  if (a.size() == 0 || n < 2 * m + 1) return NAN;
  auto usable = [&](Eigen::Index i) {
    return std::isfinite(x[i]) && (valid.empty() || (static_cast<size_t>(i) < valid.size() && valid[static_cast<size_t>(i)]));
  };
  std::vector<double> e;
  e.reserve(static_cast<size_t>(n));
  for (Eigen::Index i = m; i + m < n; ++i) {
    double y = 0;
    bool ok = true;
    for (Eigen::Index k = -m; k <= m && ok; ++k) {
      ok = usable(i + k);
      y += a[k + m] * x[i + k];
    }
    if (ok) e.push_back(x[i] - y);
  }
  if (e.size() < 20) return NAN;
  auto median = [](std::vector<double>& v) {
    const auto mid = v.begin() + static_cast<long>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
  };
  const double med = median(e);
  for (double& r : e) r = std::abs(r - med);
  const double mad = median(e);
  const double residual_share = 1.0 - a[m];  // 1 - alpha_0
  return residual_share > 0 ? 1.4826 * mad / std::sqrt(residual_share) : NAN;
}

double combined_noise_gain(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double c) {
  const Eigen::Index ma = a.size() / 2, mb = b.size() / 2, m = std::max(ma, mb);
  double g = 0;
  for (Eigen::Index k = -m; k <= m; ++k) {
    const double ak = std::abs(k) <= ma ? a[k + ma] : 0.0;
    const double bk = std::abs(k) <= mb ? b[k + mb] : 0.0;
    g += (ak + c * bk) * (ak + c * bk);
  }
  return g;
}

}  // namespace trolley::filters
