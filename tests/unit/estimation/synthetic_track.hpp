#pragma once
// A synthetic track with known truth for the estimation tests, written independently of the
// filter: the centre line is integrated from a curvature diagram in 1 mm chainage steps (straight,
// clothoid, circle R = 500 m, clothoid, straight), with a gradient change, a cant ramp on the
// clothoids, a gauge wave and a speed that varies around 1.2 m/s.
#include <cmath>
#include <random>
#include <vector>

#include "processing/estimation/absolute_model.hpp"

namespace trolley::test {

struct TruthEpoch {
  double t_s, l, v, tau, kappa, beta, cant_rate, gauge, E, N, H, alpha;
};

struct SyntheticTrack {
  static constexpr double kStep = 0.001;  // chainage integration step, m
  std::vector<double> E, N, H, tau;
  double length_m;

  static double kappa_at(double l) {
    const double k1 = 1.0 / 500.0;
    if (l < 80) return 0.0;
    if (l < 140) return k1 * (l - 80) / 60;
    if (l < 260) return k1;
    if (l < 320) return k1 * (320 - l) / 60;
    return 0.0;
  }
  static double beta_at(double l) {  // cant 100 mm on 1500 mm in the circle
    const double b1 = std::asin(0.1 / 1.5);
    if (l < 80) return 0.0;
    if (l < 140) return b1 * (l - 80) / 60;
    if (l < 260) return b1;
    if (l < 320) return b1 * (320 - l) / 60;
    return 0.0;
  }
  static double cant_rate_at(double l) {
    const double b1 = std::asin(0.1 / 1.5);
    if (l >= 80 && l < 140) return b1 / 60;
    if (l >= 260 && l < 320) return -b1 / 60;
    return 0.0;
  }
  static double alpha_at(double l) {  // 4 per mil, a smooth change to -2 per mil between 150 and 250 m
    if (l < 150) return 0.004;
    if (l > 250) return -0.002;
    return 0.004 - 0.006 * (l - 150) / 100;
  }
  static double gauge_at(double l) { return 1.435 + 0.002 * std::sin(l / 15.0); }

  /// start_azimuth_rad: 3.0 makes the circle carry the azimuth across +-pi (at about l = 250 m).
  explicit SyntheticTrack(double length = 400.0, double start_azimuth_rad = 0.3) : length_m(length) {
    const std::size_t n = static_cast<std::size_t>(length / kStep) + 2;
    E.resize(n), N.resize(n), H.resize(n), tau.resize(n);
    double e = 1000.0, nn = 2000.0, h = 400.0, t = start_azimuth_rad;
    for (std::size_t i = 0; i < n; ++i) {
      E[i] = e, N[i] = nn, H[i] = h, tau[i] = t;
      const double l = static_cast<double>(i) * kStep;
      const double tm = t + 0.5 * kappa_at(l + 0.5 * kStep) * kStep;  // midpoint azimuth
      e += std::sin(tm) * std::cos(alpha_at(l)) * kStep;
      nn += std::cos(tm) * std::cos(alpha_at(l)) * kStep;
      h += std::sin(alpha_at(l + 0.5 * kStep)) * kStep;
      t += kappa_at(l + 0.5 * kStep) * kStep;
    }
  }
  // Speed profile and its integral.
  static double speed(double t) { return 1.2 + 0.05 * std::sin(2 * M_PI * t / 40.0); }
  static double path(double t) { return 1.2 * t - 0.05 * 40.0 / (2 * M_PI) * (std::cos(2 * M_PI * t / 40.0) - 1.0); }

  TruthEpoch at_time(double t) const {
    TruthEpoch o{};
    o.t_s = t;
    o.l = path(t);
    o.v = speed(t);
    const double fi = o.l / kStep;
    const std::size_t i = static_cast<std::size_t>(fi);
    const double w = fi - static_cast<double>(i);
    auto lerp = [&](const std::vector<double>& c) { return c[i] + w * (c[i + 1] - c[i]); };
    o.E = lerp(E), o.N = lerp(N), o.H = lerp(H), o.tau = lerp(tau);
    o.kappa = kappa_at(o.l), o.beta = beta_at(o.l), o.cant_rate = cant_rate_at(o.l);
    o.gauge = gauge_at(o.l), o.alpha = alpha_at(o.l);
    return o;
  }
};

struct SimNoise {
  double gps_h_m = 0.008, gps_v_m = 0.020, odometer_m = 0.002, beta_rad = 0.5e-3, gauge_m = 0.3e-3,
         alpha_rad = 1.0e-3;
  double odometer_scale = 1.0005;  // true mu
  double gradient_offset_rad = 0.002;
};

/// Epochs every dt seconds (or at the given times), GPS every gps_every epochs.
inline std::vector<estimation::EpochObservations> simulate(const SyntheticTrack& track, const std::vector<double>& times,
                                                           int gps_every, const SimNoise& nz,
                                                           std::vector<TruthEpoch>& truth, unsigned seed = 7) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<estimation::EpochObservations> out;
  truth.clear();
  const double l0 = 0.0;
  for (std::size_t k = 0; k < times.size(); ++k) {
    const TruthEpoch tr = track.at_time(times[k]);
    truth.push_back(tr);
    estimation::EpochObservations o;
    o.t = GpsTime::from_ns(static_cast<int64_t>(std::llround(times[k] * 1e9)) + 1'400'000'000'000'000'000LL);
    o.mask = estimation::kObsOdometer | estimation::kObsCant | estimation::kObsGauge | estimation::kObsGradient;
    if (gps_every > 0 && k % static_cast<std::size_t>(gps_every) == 0) {
      o.mask |= estimation::kObsPosition | estimation::kObsHeight;
      o.E_m = tr.E + nz.gps_h_m * g(rng);
      o.N_m = tr.N + nz.gps_h_m * g(rng);
      o.H_m = tr.H + nz.gps_v_m * g(rng);
      o.var_E_m2 = o.var_N_m2 = nz.gps_h_m * nz.gps_h_m;
      o.var_H_m2 = nz.gps_v_m * nz.gps_v_m;
    }
    o.odometer_m = l0 + nz.odometer_scale * (tr.l - l0) + nz.odometer_m * g(rng);
    o.beta_rad = tr.beta + nz.beta_rad * g(rng);
    o.gauge_m = tr.gauge + nz.gauge_m * g(rng);
    o.alpha_rad = tr.alpha - nz.gradient_offset_rad + nz.alpha_rad * g(rng);
    out.push_back(o);
  }
  return out;
}

inline std::vector<double> uniform_times(double duration_s, double dt_s) {
  std::vector<double> t;
  for (double s = 0.0; s <= duration_s + 1e-9; s += dt_s) t.push_back(s);
  return t;
}

inline estimation::AbsoluteModelParams params_for(const SimNoise& nz) {
  estimation::AbsoluteModelParams p;
  p.noise.odometer_m = nz.odometer_m;
  p.noise.beta_rad = nz.beta_rad;
  p.noise.gauge_m = nz.gauge_m;
  p.noise.gradient_rad = nz.alpha_rad;
  return p;
}

}  // namespace trolley::test
