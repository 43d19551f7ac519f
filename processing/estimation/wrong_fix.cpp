// trolley::estimation — wrong-fix detection on smoothed GPS residuals; see wrong_fix.hpp.
#include "processing/estimation/wrong_fix.hpp"

#include <algorithm>
#include <cmath>

namespace trolley::estimation {
namespace {

// Components of the test: across-track (grid residual on the right normal of the azimuth) and
// height, each normalised by its sigma. Not along-track: there the odometer's scale walk lets the
// smoothed chainage drift by centimetres wherever fixes are left out (inside a stretch that is
// being tested), which makes steps of its own.
constexpr int kComponents = 2;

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
  // Normalised residuals of the valid epochs, with prefix sums per component.
  std::vector<std::size_t> idx;
  std::vector<double> t, z[kComponents];
  for (std::size_t k = 0; k < n; ++k) {
    const auto& e = r[k];
    if (!e.valid || !(e.sigma_h_m > 0) || !(e.sigma_v_m > 0) || !std::isfinite(e.dE_m) || !std::isfinite(e.dN_m) ||
        !std::isfinite(e.dH_m) || !std::isfinite(e.t_s) || !std::isfinite(e.azimuth_rad))
      continue;
    idx.push_back(k);
    t.push_back(e.t_s);
    z[0].push_back((e.dE_m * std::cos(e.azimuth_rad) - e.dN_m * std::sin(e.azimuth_rad)) / e.sigma_h_m);  // across, right +
    z[1].push_back(e.dH_m / e.sigma_v_m);
  }
  const std::size_t m = idx.size();
  const auto min_n = static_cast<std::size_t>(std::max(p.min_epochs, 1));
  if (m < 2 * min_n) return out;
  std::vector<double> sum[kComponents];
  for (int c = 0; c < kComponents; ++c) {
    sum[c].assign(m + 1, 0.0);
    for (std::size_t i = 0; i < m; ++i) sum[c][i + 1] = sum[c][i] + z[c][i];
  }
  // Segment of each epoch: a new one after more than max_gap_s without a valid fix.
  std::vector<std::size_t> seg_begin(m), seg_end(m);
  for (std::size_t i = 0, b = 0; i < m; ++i) {
    if (i > 0 && t[i] - t[i - 1] > p.max_gap_s) b = i;
    seg_begin[i] = b;
  }
  for (std::size_t i = m, e = m; i-- > 0;) {
    seg_end[i] = e;
    if (i > 0 && t[i] - t[i - 1] > p.max_gap_s) e = i;
  }
  // Step estimate at i: mean over [t_i, t_i + w) minus mean over [t_i - w, t_i), in its segment.
  std::vector<double> step[kComponents];
  for (auto& v : step) v.assign(m, NAN);
  std::vector<uint8_t> tested(m, 0);
  std::size_t lo = 0, hi = 0, typical = 0;
  for (std::size_t i = 0; i < m; ++i) {
    lo = std::max(lo, seg_begin[i]);
    while (lo < i && t[lo] < t[i] - p.half_window_s) ++lo;
    hi = std::max(hi, i);
    while (hi < seg_end[i] && t[hi] < t[i] + p.half_window_s) ++hi;
    const std::size_t nb = i - lo, na = hi - i;
    if (nb < min_n || na < min_n) continue;
    tested[i] = 1;
    typical = std::max(typical, std::min(nb, na));
    for (int c = 0; c < kComponents; ++c)
      step[c][i] = (sum[c][hi] - sum[c][i]) / static_cast<double>(na) - (sum[c][i] - sum[c][lo]) / static_cast<double>(nb);
  }
  // Robust centre and scale per component. The floor (half the scale of a step of white unit
  // noise) keeps a smoother that follows its fixes closely (tiny MAD) from turning ordinary
  // scatter into steps.
  double med[kComponents], s[kComponents];
  const double floor = 0.5 * std::sqrt(2.0 / static_cast<double>(std::max<std::size_t>(typical, 1)));
  for (int c = 0; c < kComponents; ++c) {
    std::vector<double> v;
    v.reserve(m);
    for (std::size_t i = 0; i < m; ++i)
      if (tested[i]) v.push_back(step[c][i]);
    if (v.size() < min_n) return out;
    med[c] = median_of(v);
    for (double& x : v) x = std::fabs(x - med[c]);
    s[c] = std::max(1.4826 * median_of(std::move(v)), floor);
    out.scale[c] = s[c];
  }
  std::vector<double> chi2(m, 0.0);
  for (std::size_t i = 0; i < m; ++i) {
    if (!tested[i]) continue;
    for (int c = 0; c < kComponents; ++c) {
      const double u = (step[c][i] - med[c]) / s[c];
      chi2[i] += u * u;
    }
  }
  // Steps: local maxima above the threshold within +-half_window_s in the segment (ties: the first).
  std::vector<std::size_t> steps;
  for (std::size_t i = 0; i < m; ++i) {
    if (!tested[i] || !(chi2[i] > p.chi2_threshold)) continue;
    bool peak = true;
    for (std::size_t j = i; j-- > seg_begin[i] && t[j] > t[i] - p.half_window_s;) peak = peak && chi2[j] < chi2[i];
    for (std::size_t j = i + 1; j < seg_end[i] && t[j] < t[i] + p.half_window_s; ++j) peak = peak && chi2[j] <= chi2[i];
    if (peak) steps.push_back(i);
  }
  out.steps = steps.size();
  // Pair a step with the next one when it returns (opposite direction, same segment, in time).
  auto opposition = [&](std::size_t a, std::size_t b) {
    double ab = 0, aa = 0, bb = 0;
    for (int c = 0; c < kComponents; ++c) {
      const double ua = (step[c][a] - med[c]) / s[c], ub = (step[c][b] - med[c]) / s[c];
      ab += ua * ub, aa += ua * ua, bb += ub * ub;
    }
    return -ab / std::sqrt(aa * bb);
  };
  std::vector<uint8_t> flag(m, 0);
  for (std::size_t q = 0; q + 1 < steps.size(); ++q) {
    const std::size_t a = steps[q], b = steps[q + 1];
    if (seg_begin[a] != seg_begin[b] || t[b] - t[a] > p.max_duration_s || opposition(a, b) < p.min_opposition) continue;
    const auto d = static_cast<std::size_t>(std::max(p.dilate_epochs, 0));
    const std::size_t from = a > seg_begin[a] + d ? a - d : seg_begin[a];
    const std::size_t to = std::min(b + d, seg_end[b]);  // exclusive: b itself is the first good fix
    for (std::size_t i = from; i < to; ++i) flag[i] = 1;
    ++q;  // b closed this stretch
  }
  for (std::size_t i = 0; i < m; ++i) out.suspect[idx[i]] = flag[i];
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
