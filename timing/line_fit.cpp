#include "timing/line_fit.hpp"

#include <cmath>

namespace trolley::timing {

GpsTime LineFit::predict(HostTime t) const {
  const int64_t dt = t.ns() - t_ref;
  const double x = static_cast<double>(dt) * 1e-9;
  return GpsTime::from_ns(g_ref + dt + std::llround(a_ns + b_ns_per_s * x));
}

double LineFit::residual_ns(HostTime t, GpsTime g) const {
  const int64_t dt = t.ns() - t_ref;
  const double x = static_cast<double>(dt) * 1e-9;
  const double y = static_cast<double>((g.ns() - g_ref) - dt);
  return y - (a_ns + b_ns_per_s * x);
}

double LineFit::sigma_b(double drift_prior) const {
  if (n < 2 || sxx_s2 <= 0) return drift_prior;
  return s_ns / std::sqrt(sxx_s2);
}

double LineFit::sigma_ns(HostTime t, double drift_prior) const {
  if (n == 0) return 1e18;
  const double x = static_cast<double>(t.ns() - t_ref) * 1e-9;
  const double dx = x - xbar_s;
  const double sb = sigma_b(drift_prior);
  return std::sqrt(s_ns * s_ns / n + sb * sb * dx * dx);
}

LineFit fit_line(const FitSample* s, size_t n, double s_floor_ns, double drift_fixed) {
  LineFit f;
  if (n == 0) return f;
  f.n = static_cast<int>(n);
  f.t_ref = s[n - 1].t_ns;
  f.g_ref = s[n - 1].g_ns;
  const double s0sq = s_floor_ns * s_floor_ns;
  double sw = 0, sx = 0, sy = 0;
  auto xy = [&](size_t i, double& x, double& y) {
    const int64_t dt = s[i].t_ns - f.t_ref;
    x = static_cast<double>(dt) * 1e-9;
    y = static_cast<double>((s[i].g_ns - f.g_ref) - dt);
  };
  for (size_t i = 0; i < n; ++i) {
    double x, y;
    xy(i, x, y);
    const double w = 1.0 / (s0sq + s[i].unc_ns * s[i].unc_ns + 1e-6);
    sw += w;
    sx += w * x;
    sy += w * y;
  }
  f.xbar_s = sx / sw;
  const double ybar = sy / sw;
  double sxx_w = 0, sxy_w = 0, sxx = 0;
  for (size_t i = 0; i < n; ++i) {
    double x, y;
    xy(i, x, y);
    const double w = 1.0 / (s0sq + s[i].unc_ns * s[i].unc_ns + 1e-6);
    sxx_w += w * (x - f.xbar_s) * (x - f.xbar_s);
    sxy_w += w * (x - f.xbar_s) * (y - ybar);
    sxx += (x - f.xbar_s) * (x - f.xbar_s);
  }
  f.sxx_s2 = sxx;
  f.b_ns_per_s = (n >= 2 && sxx_w > 0) ? sxy_w / sxx_w : drift_fixed;
  f.a_ns = ybar - f.b_ns_per_s * f.xbar_s;
  double r2w = 0;
  for (size_t i = 0; i < n; ++i) {
    double x, y;
    xy(i, x, y);
    const double w = 1.0 / (s0sq + s[i].unc_ns * s[i].unc_ns + 1e-6);
    const double r = y - f.a_ns - f.b_ns_per_s * x;
    r2w += w * r * r;
  }
  f.rms_ns = std::sqrt(r2w / sw);
  const double s_est = n >= 3 ? std::sqrt(r2w / sw * static_cast<double>(n) / static_cast<double>(n - 2)) : 0.0;
  f.s_ns = s_est > s_floor_ns ? s_est : s_floor_ns;
  return f;
}

}  // namespace trolley::timing
