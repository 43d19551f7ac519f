// trolley::estimation — the absolute model (thesis 5.4.3: its 13 states + the wheel curvature
// bias + the odometer path, kStateCount): states, transition, Jacobian, process noise and the
// predictions (detail/model.hpp). See absolute_model.hpp for the equations and deviations.
#include "processing/estimation/detail/model.hpp"

#include <cmath>

namespace trolley::estimation {
namespace detail {

void linearise(const StateVector& x, double dt, const AbsoluteModelParams& p, Linearisation& L, bool f_only) {
  const double v = x(kSpeed), tau = x(kAzimuth), kap = x(kCurvature), np = x(kCantRate), al = x(kGradient);
  const double st = std::sin(tau), ct = std::cos(tau), sa = std::sin(al), ca = std::cos(al);
  const double dt2 = dt * dt, dt3 = dt2 * dt;
  StateVector& f = L.fx;
  f = x;
  f(kEasting) += v * st * dt + 0.5 * v * v * kap * ct * dt2;   // (5.45)
  f(kNorthing) += v * ct * dt - 0.5 * v * v * kap * st * dt2;  // (5.46)
  f(kChainage) += v * dt;                                      // (5.47)
  f(kAzimuth) += kap * v * dt;                                 // (5.49)
  f(kCantAngle) += np * v * dt;                                // (5.51)
  f(kHeight) += v * sa * dt;                                   // (5.55)
  f(kOdometerPath) += x(kOdometerScale) * v * dt;              // o' = mu v (replaces (5.67)'s mu (l - l0))
  if (f_only) return;
  Sparse& M = L.M;  // (5.58)-(5.64), in the order of kMRow / kMCol
  const double m[kMEntries] = {st * dt + v * kap * ct * dt2,
                               v * ct * dt - 0.5 * v * v * kap * st * dt2,
                               0.5 * v * v * ct * dt2,
                               ct * dt - v * kap * st * dt2,
                               -v * st * dt - 0.5 * v * v * kap * ct * dt2,
                               -0.5 * v * v * st * dt2,
                               dt,
                               kap * dt,
                               v * dt,
                               np * dt,
                               v * dt,
                               sa * dt,
                               v * ca * dt,
                               x(kOdometerScale) * dt,
                               v * dt};
  M.n = 0;
  for (int e = 0; e < kMEntries; ++e) M.add(kMRow[e], kMCol[e], m[e]);
  // Gamma (re-derived (5.78), see header) and Q (5.76) scaled to the reference interval.
  SparseGamma& G = L.G;
  for (int c = 0; c < kGammaColumns; ++c) G.n[c] = 0;
  const double adt = std::fabs(dt);
  const double scale = p.reference_interval_s > 0.0 && adt > 0.0 ? p.reference_interval_s / adt : 1.0;
  const ProcessNoise& q = p.process;
  const double vdt = v * dt;
  G.add(0, red(kEasting), 0.5 * st * dt2);
  G.add(0, red(kNorthing), 0.5 * ct * dt2);
  G.add(0, red(kChainage), 0.5 * dt2);
  G.add(0, red(kSpeed), dt);
  G.add(0, red(kAzimuth), 0.5 * kap * dt2);
  G.add(0, red(kHeight), 0.5 * sa * dt2);
  G.add(0, red(kOdometerPath), 0.5 * x(kOdometerScale) * dt2);
  G.q[0] = q.tangential_accel_m_s2 * q.tangential_accel_m_s2 * scale;
  G.add(1, red(kEasting), ct * v * v * v * dt3 / 6.0);
  G.add(1, red(kNorthing), -st * v * v * v * dt3 / 6.0);
  G.add(1, red(kAzimuth), 0.5 * v * v * dt2);
  G.add(1, red(kCurvature), vdt);
  G.q[1] = q.curvature_rate_per_m2 * q.curvature_rate_per_m2 * scale;
  G.add(2, red(kCantAngle), 0.5 * v * v * dt2);
  G.add(2, red(kCantRate), vdt);
  G.q[2] = q.cant_second_derivative_rad_m2 * q.cant_second_derivative_rad_m2 * scale;
  G.add(3, red(kOdometerScale), vdt);
  G.add(3, red(kOdometerPath), 0.5 * v * v * dt2);  // o gains the walk of mu over the step
  G.q[3] = p.fix_odometer_scale ? 0.0 : q.odometer_scale_rate_per_m * q.odometer_scale_rate_per_m * scale;
  G.gauge_v = vdt;  // zeta: s += v dt
  G.q[4] = q.gauge_rate_m_per_m * q.gauge_rate_m_per_m * scale;
  G.add(5, red(kHeight), 0.5 * v * v * ca * dt2);
  G.add(5, red(kGradient), vdt);
  G.q[5] = q.vertical_curvature_per_m * q.vertical_curvature_per_m * scale;
  G.add(6, red(kGradientOffset), vdt);
  G.q[6] = p.fix_gradient_offset ? 0.0 : q.gradient_offset_rate_rad_m * q.gradient_offset_rate_rad_m * scale;
  G.add(7, red(kCurvatureBias), 1.0);  // a walk per sqrt(m) of path: variance sigma^2 |v dt|
  G.q[7] = q.curvature_bias_per_m_sqrt_m * q.curvature_bias_per_m_sqrt_m * std::fabs(vdt);
}

void predict_forward(StateVector& x, Cov& P, double dt, const AbsoluteModelParams& p, const StateVector* ref,
                     Linearisation& L) {
  if (ref) {
    linearise(*ref, dt, p, L);
    x = L.fx + apply(L.M, deviation(x, *ref));  // f(ref) + Phi (x - ref)
  } else {
    linearise(x, dt, p, L);
    x = L.fx;
  }
  congruence(P, L.M);
  add_process_noise(P, L.G);
  symmetrise(P);  // (5.30)
}

void predict_backward(StateVector& x, Cov& P, double dt, const AbsoluteModelParams& p, const StateVector* ref,
                      Linearisation& L) {
  if (ref) {
    linearise(*ref, dt, p, L);
    const Sparse Mi = inverse_of(L.M);
    x = *ref + apply(Mi, deviation(x, L.fx));
  } else {
    // Newton on f(y) = x, starting from the first-order backward step.
    const StateVector target = x;
    linearise(target, dt, p, L, true);
    StateVector y = target - (L.fx - target);
    // One Newton step suffices: the first-order start is off by O(dt^2) in the rates, the step
    // leaves O(dt^4). The Jacobians for the covariance are those at the start point y0, which
    // differ from the ones at the solution by O(dt^2) relative (the unit tests check the
    // two-filter smoother against RTS).
    linearise(y, dt, p, L);
    y -= apply(inverse_of(L.M), L.fx - target);
    x = y;
  }
  add_process_noise(P, L.G);
  congruence(P, inverse_of(L.M));
  symmetrise(P);
}

}  // namespace detail

using namespace detail;

const char* state_name(int i) {
  static const char* const names[N] = {"E_m",     "N_m",          "chainage_m", "speed_m_s", "azimuth_rad",
                                       "curvature_per_m", "cant_angle_rad", "cant_rate_rad_per_m",
                                       "odometer_scale", "gauge_m", "H_m", "gradient_rad", "gradient_offset_rad",
                                       "curvature_bias_per_m", "odometer_path_m"};
  return i >= 0 && i < N ? names[i] : "?";
}

StateSigma default_initial_sigma() {
  StateSigma s;
  s << 1.0, 1.0, 0.01, 0.5, 0.1, 0.01, 0.01, 0.001, 1e-3, 0.01, 1.0, 0.01, 0.005, 1e-3, 0.01;
  return s;
}

StateSigma default_diffuse_sigma() { return 1000.0 * default_initial_sigma(); }

StateSigma default_backward_ekf_sigma() {
  StateSigma s = default_diffuse_sigma();
  const StateSigma init = default_initial_sigma();
  for (int i : {static_cast<int>(kSpeed), static_cast<int>(kAzimuth), static_cast<int>(kCurvature),
                static_cast<int>(kCantRate), static_cast<int>(kOdometerScale)})
    s(i) = init(i);
  return s;
}

StateVector propagate(const StateVector& x, double dt_s) {
  Linearisation L;
  linearise(x, dt_s, AbsoluteModelParams{}, L);
  return L.fx;
}

}  // namespace trolley::estimation
