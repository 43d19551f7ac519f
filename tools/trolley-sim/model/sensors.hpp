#pragma once
// Sensor models of the simulated trolley (thesis ch. 4).
#include <array>
#include <cstdint>

#include "tools/trolley-sim/model/random.hpp"
#include "tools/trolley-sim/model/scenario.hpp"

namespace trolley::sim {

/// Inclination sensor dynamics: the pendulum of (4.32)/(4.33),
///   x'' + 2 D w0 x' + w0^2 x = w0^2 u      (u = apparent inclination (4.31))
/// followed by the sensor's first-order output filter y' = (x - y) / tau. A pendulum with
/// f0 = 20 Hz and D = 0.7 alone lags a ramp by only 2D/w0 = 11 ms, yet the thesis measured and
/// corrects a response time T_R = 0.3 s (4.4.5, (4.36)); the output filter supplies the rest:
/// tau = T_R - 2D/w0, so the cascade's ramp lag equals T_R. Discretised exactly (zero-order
/// hold of the input over each step, transition matrix by series), step `dt_s`.
class InclinometerDynamics {
 public:
  void configure(double f0_hz, double damping, double response_time_s, double dt_s);
  /// Settles all states at input `u`.
  void reset(double u);
  /// Advances one step of dt with input `u` held; returns the output.
  double step(double u);
  double output() const { return x_[2]; }
  double dt() const { return dt_; }
  double filter_tau() const { return tau_; }

 private:
  std::array<std::array<double, 3>, 3> phi_{};
  std::array<double, 3> gamma_{};
  std::array<double, 3> x_{};
  double dt_ = 1e-3, tau_ = 0;
};

/// Apparent inclinations at the sensor, (4.31) inverted (measured = true + a/g per axis):
/// long axis alpha (nose up +): atan(gradient) + a_x/g; cross axis beta (right side down +):
/// roll - a_c/g with the centripetal acceleration a_c = v^2 kappa pointing to the right.
/// Then collimation: the body (alpha, beta) seen in the sensor's pivoted (delta) and sheared
/// (epsilon) axes, the inverse of (4.3)-(4.5).
void collimate(double alpha, double beta, double delta, double epsilon, double& alpha_s,
               double& beta_s);

/// First-order Gauss-Markov process: e_k = e_{k-1} exp(-dt/T) + sigma sqrt(1-exp(-2dt/T)) w.
class GaussMarkov {
 public:
  void configure(double sigma, double tau_s) { sigma_ = sigma; tau_ = tau_s; }
  double step(double dt_s, Rng& rng);
  void start(Rng& rng) { e_ = sigma_ * rng.normal(); }
  double value() const { return e_; }

 private:
  double sigma_ = 0, tau_ = 1, e_ = 0;
};

/// Quantises an angle to the transducer resolution (0.03 deg: 0.08 mm on the 0.15 m lever).
double quantise(double value, double step);

}  // namespace trolley::sim
