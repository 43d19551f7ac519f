// trolley::filters — reconstruction (4.1)-(4.2), MAD labelling (5.2)-(5.4), polynomial FIR
// filters (5.5)-(5.17), local polynomials and synchronisation (5.18). One translation unit on
// purpose: Eigen is compile-heavy and the project is built twice in CI.
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "processing/filters/mad.hpp"
#include "processing/filters/polyfir.hpp"
#include "processing/filters/reconstruct.hpp"
#include "processing/filters/sync.hpp"

namespace trolley::filters {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Normal-equation matrices bounded by kMaxPolyOrder + 1: no heap allocation per fit.
using SmallMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxPolyOrder + 1, kMaxPolyOrder + 1>;
using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxPolyOrder + 1, 1>;

// d^d/du^d of u^j at u, for j = 0..order, into w.
void derivative_row(int order, int d, double u, SmallVec& w) {
  w.setZero(order + 1);
  for (int j = d; j <= order; ++j) {
    double f = 1.0;
    for (int q = 0; q < d; ++q) f *= static_cast<double>(j - q);
    w(j) = f * std::pow(u, j - d);
  }
}

bool usable(std::span<const double> x, std::span<const uint8_t> valid, std::size_t j) {
  return std::isfinite(x[j]) && (valid.empty() || valid[j] != 0);
}


// Sums of s^k (k = 0..2P) into S and of s^k x (k = 0..P) into B over the usable samples of
// [first, last], s = (u - u0) / h the centred and scaled abscissa.
template <int P>
void power_sums(std::span<const double> u, std::span<const double> x, std::span<const uint8_t> valid,
                std::size_t first, std::size_t last, double u0, double h, double* S, double* B) {
  double s_acc[2 * P + 1] = {}, b_acc[P + 1] = {};
  for (std::size_t j = first; j <= last; ++j) {
    if (!usable(x, valid, j)) continue;
    const double s = (u[j] - u0) / h;
    const double xj = x[j];
    double pw = 1.0;
    for (int q = 0; q <= P; ++q, pw *= s) s_acc[q] += pw, b_acc[q] += pw * xj;
    for (int q = P + 1; q <= 2 * P; ++q, pw *= s) s_acc[q] += pw;
  }
  for (int q = 0; q <= 2 * P; ++q) S[q] = s_acc[q];
  for (int q = 0; q <= P; ++q) B[q] = b_acc[q];
}

}  // namespace

// ---- reconstruction --------------------------------------------------------------------------

double ratiometric(double u_v, double u_gnd_v, double u_ref_v) {
  const double span = u_ref_v - u_gnd_v;
  if (!std::isfinite(u_v) || !std::isfinite(span) || !(span > 0.0)) return kNaN;
  return (u_v - u_gnd_v) / span;
}

Eigen::VectorXd ratiometric(const Eigen::VectorXd& u_v, const Eigen::VectorXd& u_gnd_v,
                            const Eigen::VectorXd& u_ref_v) {
  const Eigen::Index n = std::min({u_v.size(), u_gnd_v.size(), u_ref_v.size()});
  Eigen::VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) y(i) = ratiometric(u_v(i), u_gnd_v(i), u_ref_v(i));
  return y;
}

Eigen::VectorXd reconstruct(const Eigen::VectorXd& u_v, const Eigen::VectorXd& u_gnd_v,
                            const Eigen::VectorXd& u_ref_v, const LinearCharacteristic& curve) {
  Eigen::VectorXd y = ratiometric(u_v, u_gnd_v, u_ref_v);
  for (Eigen::Index i = 0; i < y.size(); ++i) y(i) = curve.apply(y(i));
  return y;
}

// ---- MAD -------------------------------------------------------------------------------------

MadResult mad_label(const Eigen::VectorXd& x, const MadParams& params_in) {
  MadParams p = params_in;
  if (p.window < 3) p.window = 3;
  if (p.window % 2 == 0) ++p.window;
  if (!(p.k > 0.0)) p.k = 4.0;
  const std::size_t n = static_cast<std::size_t>(x.size());
  const std::size_t w = static_cast<std::size_t>(p.window);
  MadResult r;
  r.label.assign(n, SampleLabel::Good);
  r.substituted = x;
  r.median = Eigen::VectorXd::Constant(x.size(), kNaN);
  r.mad = Eigen::VectorXd::Constant(x.size(), kNaN);
  // The finite values of the current window [s, e), kept sorted: from one sample to the next the
  // window gains at most one value and loses at most one, an O(window) insert / erase instead of
  // two selections per sample.
  std::vector<double> win;
  win.reserve(w + 1);
  std::size_t ws = 0, we = 0;  // the window `win` holds
  auto add = [&](double v) {
    if (std::isfinite(v)) win.insert(std::upper_bound(win.begin(), win.end(), v), v);
  };
  auto drop = [&](double v) {
    if (std::isfinite(v)) win.erase(std::lower_bound(win.begin(), win.end(), v));
  };
  for (std::size_t i = 0; i < n; ++i) {
    // Full-width window, shifted inwards at the edges.
    std::size_t s = i >= w / 2 ? i - w / 2 : 0;
    if (n >= w && s + w > n) s = n - w;
    const std::size_t e = std::min(n, s + w);
    for (; we < e; ++we) add(x(static_cast<Eigen::Index>(we)));
    for (; ws < s; ++ws) drop(x(static_cast<Eigen::Index>(ws)));
    const auto ii = static_cast<Eigen::Index>(i);
    if (!std::isfinite(x(ii))) {
      r.label[i] = SampleLabel::Missing;
      ++r.missing;
      continue;
    }
    const std::size_t c = win.size();
    if (c < 3) continue;
    // Median: the middle value, or the mean of the two middle values for an even count.
    const double med = c % 2 == 1 ? win[c / 2] : 0.5 * (win[c / 2 - 1] + win[c / 2]);
    // Median of |x_j - med| (5.2): the deviations below and above med are each sorted (walking
    // outwards from med), so a merge of the two up to rank c / 2 gives it.
    std::size_t lo = static_cast<std::size_t>(std::lower_bound(win.begin(), win.end(), med) - win.begin());
    std::size_t hi = lo;  // next above: win[hi]; next below: win[lo - 1]
    double prev = 0.0, cur = 0.0;
    for (std::size_t rank = 0; rank <= c / 2; ++rank) {
      prev = cur;
      const bool take_low = hi >= c || (lo > 0 && med - win[lo - 1] <= win[hi] - med);
      cur = take_low ? med - win[--lo] : win[hi++] - med;
    }
    const double dev_med = c % 2 == 1 ? cur : 0.5 * (prev + cur);
    const double mad = std::max(dev_med, p.mad_floor);  // (5.2)
    r.median(ii) = med;
    r.mad(ii) = mad;
    const double d = std::fabs(x(ii) - med);  // (5.4)
    if (d > p.k * mad) {                      // (5.3)
      r.label[i] = SampleLabel::Blunder;
      r.substituted(ii) = med;
      ++r.blunders;
    }
  }
  return r;
}

// ---- polynomial fits -------------------------------------------------------------------------

bool PolyFirSpec::valid() const {
  const int d = static_cast<int>(derivative);
  return half_width >= 1 && order >= 0 && order <= kMaxPolyOrder && order < 2 * half_width + 1 && d >= 0 &&
         d <= 2 && d <= order;
}

Eigen::VectorXd poly_fir_coefficients(const PolyFirSpec& spec, int at) {
  if (!spec.valid() || at < -spec.half_width || at > spec.half_width) return {};
  const int m = spec.half_width, p = spec.order, d = static_cast<int>(spec.derivative);
  const int nb = 2 * m + 1;
  // Abscissae scaled to [-1, 1] (u = k / m) for conditioning; the derivative is rescaled by 1/m^d.
  Eigen::MatrixXd V(nb, p + 1);
  for (int r = 0; r < nb; ++r) {
    const double u = static_cast<double>(r - m) / m;
    double pw = 1.0;
    for (int j = 0; j <= p; ++j, pw *= u) V(r, j) = pw;
  }
  SmallVec w;
  derivative_row(p, d, static_cast<double>(at) / m, w);
  // alpha = V (V^T V)^{-1} w, via QR of V for accuracy.
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(V);
  const Eigen::MatrixXd R = qr.matrixR().topLeftCorner(p + 1, p + 1).triangularView<Eigen::Upper>();
  // V P = Q R  =>  (V^T V)^{-1} = P R^{-1} R^{-T} P^T
  Eigen::VectorXd wp = qr.colsPermutation().transpose() * Eigen::VectorXd(w);
  Eigen::VectorXd y = R.transpose().triangularView<Eigen::Lower>().solve(wp);
  Eigen::VectorXd c = R.triangularView<Eigen::Upper>().solve(y);
  Eigen::VectorXd cc = qr.colsPermutation() * c;
  Eigen::VectorXd alpha = V * cc;
  return alpha / std::pow(static_cast<double>(m), d);
}

double poly_fir_noise_gain(const Eigen::VectorXd& coefficients) { return coefficients.squaredNorm(); }

double local_poly_eval(std::span<const double> u, std::span<const double> x, std::size_t first, std::size_t last,
                       double u0, int order, Derivative derivative, std::span<const uint8_t> valid) {
  const int d = static_cast<int>(derivative);
  if (order < 0 || order > kMaxPolyOrder || d > order || last >= u.size() || last >= x.size() || first > last)
    return kNaN;
  double h = 0.0;
  std::size_t count = 0;
  for (std::size_t j = first; j <= last; ++j) {
    if (!usable(x, valid, j)) continue;
    h = std::max(h, std::fabs(u[j] - u0));
    ++count;
  }
  if (count < static_cast<std::size_t>(order + 1) || !(h > 0.0) || !std::isfinite(h)) return kNaN;
  // Normal equations from power sums: A(i, k) = sum s^(i+k), b(i) = sum s^i x (2 order + 1 and
  // order + 1 scalars per sample instead of an outer product); unrolled per order.
  double S[2 * kMaxPolyOrder + 1] = {}, B[kMaxPolyOrder + 1] = {};
  switch (order) {
    case 0: power_sums<0>(u, x, valid, first, last, u0, h, S, B); break;
    case 1: power_sums<1>(u, x, valid, first, last, u0, h, S, B); break;
    case 2: power_sums<2>(u, x, valid, first, last, u0, h, S, B); break;
    case 3: power_sums<3>(u, x, valid, first, last, u0, h, S, B); break;
    case 4: power_sums<4>(u, x, valid, first, last, u0, h, S, B); break;
    case 5: power_sums<5>(u, x, valid, first, last, u0, h, S, B); break;
    case 6: power_sums<6>(u, x, valid, first, last, u0, h, S, B); break;
    default: power_sums<7>(u, x, valid, first, last, u0, h, S, B); break;
  }
  static_assert(kMaxPolyOrder == 7, "power_sums dispatch covers orders 0..7");
  const int np = order + 1;
  SmallMat A(np, np);
  SmallVec b(np);
  for (int i = 0; i < np; ++i) {
    b(i) = B[i];
    for (int k = 0; k < np; ++k) A(i, k) = S[i + k];
  }
  const Eigen::LDLT<SmallMat> ldlt(A);
  if (ldlt.info() != Eigen::Success) return kNaN;
  const SmallVec c = ldlt.solve(b);
  // Evaluated at s = 0: the d-th derivative is d! c_d / h^d.
  double f = 1.0;
  for (int q = 2; q <= d; ++q) f *= q;
  const double out = f * c(d) / std::pow(h, d);
  return std::isfinite(out) ? out : kNaN;
}

Eigen::VectorXd poly_fir_apply(const Eigen::VectorXd& x, double dt, const PolyFirSpec& spec, EdgeMode edges,
                               std::span<const uint8_t> valid) {
  const std::size_t n = static_cast<std::size_t>(x.size());
  Eigen::VectorXd y = Eigen::VectorXd::Constant(x.size(), kNaN);
  if (!spec.valid() || !(dt > 0.0) || n == 0) return y;
  const int m = spec.half_width, p = spec.order, d = static_cast<int>(spec.derivative);
  const std::size_t nb = static_cast<std::size_t>(2 * m + 1);
  const double scale = 1.0 / std::pow(dt, d);
  std::span<const double> xs(x.data(), n);
  // Abscissae in sample units for the fallback fits.
  std::vector<double> k(n);
  for (std::size_t i = 0; i < n; ++i) k[i] = static_cast<double>(i);
  // Prefix count of unusable samples: a window is a plain convolution only when it has none.
  std::vector<std::size_t> bad(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) bad[i + 1] = bad[i] + (usable(xs, valid, i) ? 0 : 1);
  std::vector<Eigen::VectorXd> coeff(nb);
  for (int a = -m; a <= m; ++a) coeff[static_cast<std::size_t>(a + m)] = poly_fir_coefficients(spec, a);
  for (std::size_t i = 0; i < n; ++i) {
    const bool edge = i < static_cast<std::size_t>(m) || i + static_cast<std::size_t>(m) >= n;
    if (edge && edges == EdgeMode::Discard) continue;
    if (n < nb) {  // shorter than one window: one fit over everything
      if (bad[n] + static_cast<std::size_t>(p + 2) > n) continue;
      y(static_cast<Eigen::Index>(i)) = scale * local_poly_eval(k, xs, 0, n - 1, k[i], p, spec.derivative, valid);
      continue;
    }
    std::size_t s = i >= static_cast<std::size_t>(m) ? i - static_cast<std::size_t>(m) : 0;
    if (s + nb > n) s = n - nb;
    const std::size_t nbad = bad[s + nb] - bad[s];
    const auto ii = static_cast<Eigen::Index>(i);
    if (nbad == 0) {
      const Eigen::VectorXd& c = coeff[i - s];  // offset at = i - (s + m), index at + m
      double acc = 0.0;
      for (std::size_t q = 0; q < nb; ++q) acc += c(static_cast<Eigen::Index>(q)) * xs[s + q];
      y(ii) = scale * acc;
    } else if (nb - nbad >= static_cast<std::size_t>(p + 2)) {
      y(ii) = scale * local_poly_eval(k, xs, s, s + nb - 1, k[i], p, spec.derivative, valid);
    }
  }
  return y;
}

Eigen::VectorXd local_poly_filter(const Eigen::VectorXd& u, const Eigen::VectorXd& x, double half_window, int order,
                                  Derivative derivative, std::span<const uint8_t> valid) {
  const std::size_t n = static_cast<std::size_t>(std::min(u.size(), x.size()));
  Eigen::VectorXd y = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(n), kNaN);
  std::span<const double> us(u.data(), n), xs(x.data(), n);
  // Prefix count of usable samples: the count of a window in O(1).
  std::vector<std::size_t> good(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) good[i + 1] = good[i] + (usable(xs, valid, i) ? 1 : 0);
  std::size_t lo = 0, hi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    while (lo < i && us[i] - us[lo] > half_window) ++lo;
    if (hi < i) hi = i;
    while (hi + 1 < n && us[hi + 1] - us[i] <= half_window) ++hi;
    const std::size_t count = good[hi + 1] - good[lo];
    if (count < static_cast<std::size_t>(order + 2)) continue;
    y(static_cast<Eigen::Index>(i)) = local_poly_eval(us, xs, lo, hi, us[i], order, derivative, valid);
  }
  return y;
}

Eigen::VectorXd seconds_since(std::span<const GpsTime> t, GpsTime t0) {
  Eigen::VectorXd s(static_cast<Eigen::Index>(t.size()));
  for (std::size_t i = 0; i < t.size(); ++i) s(static_cast<Eigen::Index>(i)) = (t[i] - t0).seconds();
  return s;
}

// ---- synchronisation -------------------------------------------------------------------------

Eigen::VectorXd sync_convolve(const Eigen::VectorXd& t_samples, const Eigen::VectorXd& y,
                              const Eigen::VectorXd& t_epochs, const SyncConvolveParams& params,
                              std::span<const uint8_t> valid) {
  Eigen::VectorXd z = Eigen::VectorXd::Constant(t_epochs.size(), kNaN);
  const Eigen::Index n = std::min(t_samples.size(), y.size());
  if (n < 2) return z;
  const double dt = (t_samples(n - 1) - t_samples(0)) / static_cast<double>(n - 1);
  const Eigen::VectorXd filtered = poly_fir_apply(y.head(n), dt, params.filter, EdgeMode::Shift, valid);
  const double* b = t_samples.data();
  for (Eigen::Index e = 0; e < t_epochs.size(); ++e) {
    const double te = t_epochs(e);
    const double* it = std::lower_bound(b, b + n, te);
    Eigen::Index best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (const double* c : {it - 1, it}) {
      if (c < b || c >= b + n) continue;
      const double dd = std::fabs(*c - te);
      if (dd < bd) { bd = dd; best = c - b; }
    }
    if (best >= 0 && bd <= params.match_tolerance_s) z(e) = filtered(best);
  }
  return z;
}

Eigen::VectorXd sync_local_poly(const Eigen::VectorXd& t_samples, const Eigen::VectorXd& y,
                                const Eigen::VectorXd& t_epochs, const SyncPolyParams& params,
                                std::span<const uint8_t> valid) {
  Eigen::VectorXd z = Eigen::VectorXd::Constant(t_epochs.size(), kNaN);
  const std::size_t n = static_cast<std::size_t>(std::min(t_samples.size(), y.size()));
  if (n < 2 || params.samples_per_side < 1) return z;
  std::span<const double> ts(t_samples.data(), n), ys(y.data(), n);
  const std::size_t need = static_cast<std::size_t>(params.samples_per_side);
  for (Eigen::Index e = 0; e < t_epochs.size(); ++e) {
    const double te = t_epochs(e);
    if (!(te >= ts[0] && te <= ts[n - 1])) continue;
    const std::size_t right0 = static_cast<std::size_t>(std::upper_bound(ts.begin(), ts.end(), te) - ts.begin());
    // Walk outwards collecting `need` usable samples on each side.
    std::size_t first = right0, got_left = 0;
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t j = right0; j > 0 && got_left < need; --j) {
      if (!usable(ys, valid, j - 1)) continue;
      if (got_left == 0) nearest = std::min(nearest, te - ts[j - 1]);
      first = j - 1;
      ++got_left;
    }
    std::size_t last = right0 == 0 ? 0 : right0 - 1, got_right = 0;
    for (std::size_t j = right0; j < n && got_right < need; ++j) {
      if (!usable(ys, valid, j)) continue;
      if (got_right == 0) nearest = std::min(nearest, ts[j] - te);
      last = j;
      ++got_right;
    }
    // An epoch exactly on the last sample has no right neighbour; the left side then suffices.
    if (got_left == 0 || (got_right == 0 && te != ts[n - 1]) || nearest > params.max_gap_s) continue;
    if (got_left + got_right < static_cast<std::size_t>(params.order + 1)) continue;
    z(e) = local_poly_eval(ts, ys, first, last, te, params.order, params.derivative, valid);
  }
  return z;
}

Eigen::VectorXd local_poly_filter_strided(const Eigen::VectorXd& u, const Eigen::VectorXd& x, double half_window,
                                          int order, Derivative d, Eigen::Index stride) {
  using Eigen::VectorXd;
  const Eigen::Index n = std::min(u.size(), x.size());
  if (stride <= 1 || n < 2 * stride) return local_poly_filter(u.head(n), x.head(n), half_window, order, d);
  const Eigen::Index m = (n - 1) / stride + 1;
  VectorXd us(m), xs(m);
  for (Eigen::Index j = 0; j < m; ++j) us[j] = u[j * stride], xs[j] = x[j * stride];
  const VectorXd ys = local_poly_filter(us, xs, half_window, order, d);
  VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index j = std::min(i / stride, m - 1);
    const Eigen::Index a = j * stride;
    if (a == i || j + 1 >= m) {
      y[i] = a == i ? ys[j] : ys[m - 1];
      continue;
    }
    const double w = static_cast<double>(i - a) / static_cast<double>(stride);
    y[i] = ys[j] + w * (ys[j + 1] - ys[j]);
  }
  return y;
}

}  // namespace trolley::filters
