#include "tools/trolley-sim/model/sensors.hpp"

#include <cmath>

namespace trolley::sim {

void InclinometerDynamics::configure(double f0_hz, double damping, double response_time_s,
                                     double dt_s) {
  dt_ = dt_s;
  const double w0 = 2.0 * M_PI * f0_hz;
  tau_ = std::max(0.0, response_time_s - 2.0 * damping / w0);
  using M = std::array<std::array<double, 3>, 3>;
  M A{};
  A[0] = {0.0, 1.0, 0.0};
  A[1] = {-w0 * w0, -2.0 * damping * w0, 0.0};
  const double inv_tau = tau_ > 0 ? 1.0 / tau_ : 0.0;
  A[2] = {inv_tau, 0.0, -inv_tau};
  const std::array<double, 3> B{0.0, w0 * w0, 0.0};
  // Phi = sum (A dt)^k / k!, Gamma = sum A^k dt^(k+1) / (k+1)! B. ||A dt|| ~ 0.2 at 1 ms.
  M P{};  // current term (A dt)^k / k!
  for (int i = 0; i < 3; ++i) P[i][i] = 1.0;
  M phi{};
  std::array<double, 3> gam{};
  for (int k = 0; k < 40; ++k) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) phi[i][j] += P[i][j];
    // Gamma term: P * dt / (k+1) * B
    for (int i = 0; i < 3; ++i) {
      double v = 0;
      for (int j = 0; j < 3; ++j) v += P[i][j] * B[j];
      gam[i] += v * dt_ / (k + 1);
    }
    M Q{};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double v = 0;
        for (int l = 0; l < 3; ++l) v += P[i][l] * A[l][j];
        Q[i][j] = v * dt_ / (k + 1);
      }
    P = Q;
  }
  if (tau_ <= 0) {
    // No output filter: the output follows the pendulum.
    phi[2] = phi[0];
    gam[2] = gam[0];
  }
  phi_ = phi;
  gamma_ = gam;
}

void InclinometerDynamics::reset(double u) { x_ = {u, 0.0, u}; }

double InclinometerDynamics::step(double u) {
  std::array<double, 3> n{};
  for (int i = 0; i < 3; ++i)
    n[i] = phi_[i][0] * x_[0] + phi_[i][1] * x_[1] + phi_[i][2] * x_[2] + gamma_[i] * u;
  x_ = n;
  return x_[2];
}

void collimate(double alpha, double beta, double delta, double epsilon, double& alpha_s,
               double& beta_s) {
  // (4.4) inverted: alpha' = alpha cos d - beta sin d, beta' = alpha sin d + beta cos d;
  // (4.3) inverted: alpha~ = alpha', beta~ = (beta' - alpha' / tan e) sin e.
  const double ap = alpha * std::cos(delta) - beta * std::sin(delta);
  const double bp = alpha * std::sin(delta) + beta * std::cos(delta);
  alpha_s = ap;
  beta_s = bp * std::sin(epsilon) - ap * std::cos(epsilon);
}

double GaussMarkov::step(double dt_s, Rng& rng) {
  const double r = std::exp(-dt_s / tau_);
  e_ = e_ * r + sigma_ * std::sqrt(1.0 - r * r) * rng.normal();
  return e_;
}

double quantise(double value, double step) {
  if (step <= 0) return value;
  return std::round(value / step) * step;
}

}  // namespace trolley::sim
