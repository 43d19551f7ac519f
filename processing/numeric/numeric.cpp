#include "processing/numeric/numeric.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace trolley::numeric {
namespace {
const double kNaN = std::nan("");
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

double median_step(const Eigen::VectorXd& u) {
  if (u.size() < 2) return kNaN;
  std::vector<double> d(static_cast<size_t>(u.size() - 1));
  for (Eigen::Index i = 1; i < u.size(); ++i) d[static_cast<size_t>(i - 1)] = u[i] - u[i - 1];
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

Eigen::VectorXd running_median(const Eigen::VectorXd& u, const Eigen::VectorXd& x, double half_window) {
  const Eigen::Index n = std::min(u.size(), x.size());
  Eigen::VectorXd y = Eigen::VectorXd::Constant(n, kNaN);
  double lo = kInf, hi = -kInf;
  for (Eigen::Index i = 0; i < n; ++i)
    if (std::isfinite(u[i]) && std::isfinite(x[i])) lo = std::min(lo, u[i]), hi = std::max(hi, u[i]);
  if (!(hi >= lo)) return y;
  // One bin per unit: a diverged abscissa (a chainage of 1e9 m) gives no median, not bad_alloc.
  if (!(hi - lo < 1e7)) return y;
  const auto nb = static_cast<size_t>(std::floor(hi - lo)) + 1;
  std::vector<double> sum(nb, 0.0), cnt(nb, 0.0);
  for (Eigen::Index i = 0; i < n; ++i)
    if (std::isfinite(u[i]) && std::isfinite(x[i])) {
      const auto b = std::min(nb - 1, static_cast<size_t>(u[i] - lo));
      sum[b] += x[i], cnt[b] += 1.0;
    }
  std::vector<double> med(nb, kNaN), window;
  const auto hw = static_cast<size_t>(std::max(0.0, std::round(half_window)));
  for (size_t b = 0; b < nb; ++b) {
    window.clear();
    for (size_t c = b > hw ? b - hw : 0; c <= std::min(nb - 1, b + hw); ++c)
      if (cnt[c] > 0) window.push_back(sum[c] / cnt[c]);
    if (window.empty()) continue;
    const auto mid = window.begin() + static_cast<std::ptrdiff_t>(window.size() / 2);
    std::nth_element(window.begin(), mid, window.end());
    med[b] = *mid;
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(u[i])) continue;
    const double f = std::clamp(u[i] - lo - 0.5, 0.0, static_cast<double>(nb - 1));
    const auto a = static_cast<size_t>(f);
    const size_t b = std::min(a + 1, nb - 1);
    const double w = f - static_cast<double>(a);
    y[i] = std::isfinite(med[a]) && std::isfinite(med[b]) ? med[a] + w * (med[b] - med[a]) : std::isfinite(med[a]) ? med[a] : med[b];
  }
  return y;
}

double interp(const std::vector<double>& u, const std::vector<double>& y, double x) {
  if (u.empty() || x < u.front() || x > u.back()) return kNaN;
  auto it = std::lower_bound(u.begin(), u.end(), x);
  const size_t b = static_cast<size_t>(it - u.begin());
  if (b == 0) return y[0];
  const size_t a = b - 1;
  const double w = (x - u[a]) / (u[b] - u[a]);
  return y[a] + w * (y[b] - y[a]);
}

Eigen::VectorXd to_vec(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace trolley::numeric
