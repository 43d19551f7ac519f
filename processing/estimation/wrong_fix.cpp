// trolley::estimation — wrong-fix detection on smoothed GPS residuals; see wrong_fix.hpp.
#include "processing/estimation/wrong_fix.hpp"

#include <algorithm>
#include <cmath>

namespace trolley::estimation {
namespace {

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

WrongFixResult detect_wrong_fixes(std::span<const GpsResidual> r, const WrongFixParams& p) {
  WrongFixResult out;
  const std::size_t n = r.size();
  out.suspect.assign(n, 0);
  if (!p.enabled || n == 0) return out;
  // Normalised residuals of the valid epochs.
  std::vector<std::size_t> idx;
  std::vector<double> z[3];
  for (std::size_t k = 0; k < n; ++k) {
    const auto& e = r[k];
    if (!e.valid || !(e.sigma_h_m > 0) || !(e.sigma_v_m > 0) || !std::isfinite(e.dE_m) || !std::isfinite(e.dN_m) ||
        !std::isfinite(e.dH_m))
      continue;
    idx.push_back(k);
    z[0].push_back(e.dE_m / e.sigma_h_m);
    z[1].push_back(e.dN_m / e.sigma_h_m);
    z[2].push_back(e.dH_m / e.sigma_v_m);
  }
  const std::size_t m = idx.size();
  if (m < static_cast<std::size_t>(std::max(3 * p.min_epochs, 1))) return out;
  if (p.detrend_half_window_s > 0) {
    // Running median per component over +-detrend_half_window_s (two pointers over time).
    std::vector<double> d[3], win;
    std::size_t lo = 0, hi = 0;
    for (int c = 0; c < 3; ++c) d[c].resize(m);
    for (std::size_t i = 0; i < m; ++i) {
      const double t = r[idx[i]].t_s;
      while (hi < m && r[idx[hi]].t_s <= t + p.detrend_half_window_s) ++hi;
      while (lo < i && r[idx[lo]].t_s < t - p.detrend_half_window_s) ++lo;
      for (int c = 0; c < 3; ++c) {
        win.assign(z[c].begin() + static_cast<std::ptrdiff_t>(lo), z[c].begin() + static_cast<std::ptrdiff_t>(hi));
        d[c][i] = z[c][i] - median_of(std::move(win));
      }
    }
    for (int c = 0; c < 3; ++c) z[c] = std::move(d[c]);
  }
  // Centred window means (two pointers over time).
  std::vector<double> mean[3];
  for (auto& v : mean) v.assign(m, NAN);
  std::vector<uint8_t> tested(m, 0);
  std::size_t lo = 0, hi = 0;
  double sum[3] = {0, 0, 0};
  std::size_t typical = 0;
  for (std::size_t i = 0; i < m; ++i) {
    const double t = r[idx[i]].t_s;
    while (hi < m && r[idx[hi]].t_s <= t + p.half_window_s) {
      for (int c = 0; c < 3; ++c) sum[c] += z[c][hi];
      ++hi;
    }
    while (lo < i && r[idx[lo]].t_s < t - p.half_window_s) {
      for (int c = 0; c < 3; ++c) sum[c] -= z[c][lo];
      ++lo;
    }
    const std::size_t cnt = hi - lo;
    if (cnt < static_cast<std::size_t>(p.min_epochs)) continue;
    tested[i] = 1;
    typical = std::max(typical, cnt);
    for (int c = 0; c < 3; ++c) mean[c][i] = sum[c] / static_cast<double>(cnt);
  }
  // Robust centre and scale of the window means per component. The floor (half the scale of a
  // window mean of white unit noise) keeps a smoother that follows its fixes closely (tiny MAD)
  // from turning ordinary scatter into suspects.
  double med[3], s[3];
  const double floor = 0.5 / std::sqrt(static_cast<double>(std::max<std::size_t>(typical, 1)));
  for (int c = 0; c < 3; ++c) {
    std::vector<double> v;
    v.reserve(m);
    for (std::size_t i = 0; i < m; ++i)
      if (tested[i]) v.push_back(mean[c][i]);
    if (v.size() < static_cast<std::size_t>(p.min_epochs)) return out;
    med[c] = median_of(v);
    for (double& x : v) x = std::fabs(x - med[c]);
    s[c] = std::max(1.4826 * median_of(std::move(v)), floor);
    out.scale[c] = s[c];
  }
  for (std::size_t i = 0; i < m; ++i) {
    if (!tested[i]) continue;
    double u[3], w[3], t2 = 0, uu = 0, uw = 0;
    for (int c = 0; c < 3; ++c) {
      u[c] = (mean[c][i] - med[c]) / s[c];
      w[c] = (z[c][i] - med[c]) / s[c];
      t2 += u[c] * u[c];
      uu += u[c] * u[c];
      uw += u[c] * w[c];
    }
    // Own residual along the window mean: more than half of the mean's length.
    if (t2 > p.chi2_threshold && uw > 0.5 * uu) out.suspect[idx[i]] = 1;
  }
  // Join suspects separated by short gaps, then widen every stretch (both over valid epochs).
  std::vector<uint8_t> flag(m, 0);
  for (std::size_t i = 0; i < m; ++i) flag[i] = out.suspect[idx[i]];
  std::size_t last = m;  // index of the previous suspect
  for (std::size_t i = 0; i < m; ++i) {
    if (!flag[i]) continue;
    if (last < m && i - last - 1 <= static_cast<std::size_t>(std::max(p.fill_gap_epochs, 0)))
      for (std::size_t j = last + 1; j < i; ++j) flag[j] = 1;
    last = i;
  }
  std::vector<uint8_t> widened = flag;
  const auto d = static_cast<std::size_t>(std::max(p.dilate_epochs, 0));
  for (std::size_t i = 0; i < m; ++i)
    if (flag[i])
      for (std::size_t j = i > d ? i - d : 0; j <= std::min(m - 1, i + d); ++j) widened[j] = 1;
  for (std::size_t i = 0; i < m; ++i) out.suspect[idx[i]] = widened[i];
  bool prev = false;
  for (std::size_t k = 0; k < n; ++k) {
    if (out.suspect[k]) {
      ++out.suspects;
      if (!prev) ++out.stretches;
    }
    // Invalid epochs do not break a stretch.
    if (r[k].valid) prev = out.suspect[k] != 0;
  }
  return out;
}

}  // namespace trolley::estimation
