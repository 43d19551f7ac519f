// Tests of the absolute model (kStateCount states: the thesis's 13, the wheel curvature bias, the odometer path) against closed forms and a synthetic track with known truth.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "processing/estimation/absolute_model.hpp"
#include "processing/estimation/wrong_fix.hpp"
#include "tests/unit/estimation/rts_reference.hpp"
#include "tests/unit/estimation/synthetic_track.hpp"

namespace trolley::estimation {
namespace {

using test::SimNoise;
using test::SyntheticTrack;
using test::TruthEpoch;

double truth_value(const TruthEpoch& t, int s) {
  switch (s) {
    case kEasting: return t.E;
    case kNorthing: return t.N;
    case kSpeed: return t.v;
    case kAzimuth: return t.tau;
    case kCurvature: return t.kappa;
    case kCantAngle: return t.beta;
    case kCantRate: return t.cant_rate;
    case kGauge: return t.gauge;
    case kHeight: return t.H;
    case kGradient: return t.alpha;
    default: return NAN;
  }
}

// Across-track error: the position error projected on the normal of the true azimuth.
double across(const TruthEpoch& t, const StateColumns& x, Eigen::Index k) {
  const double dE = x(kEasting, k) - t.E, dN = x(kNorthing, k) - t.N;
  return dE * std::cos(t.tau) - dN * std::sin(t.tau);
}

struct Rms {
  double sum = 0;
  int n = 0;
  void add(double e) { sum += e * e, ++n; }
  double value() const { return std::sqrt(sum / n); }
};

// The circle model (5.45)-(5.50): many small steps on a circle of radius 100 m heading north
// must land on the exact circle, right of the start for positive curvature (5.49).
TEST(AbsoluteModel, PropagationFollowsCircleClosedForm) {
  StateVector x = StateVector::Zero();
  x(kSpeed) = 1.0;
  x(kCurvature) = 0.01;
  for (int i = 0; i < 1000; ++i) x = propagate(x, 0.01);  // 10 m of arc
  const double theta = 0.1, R = 100.0;
  // Local error per step O(v^3 kappa^2 dt^3 / 6) -> < 1e-8 m over 1000 steps.
  EXPECT_NEAR(x(kEasting), R * (1 - std::cos(theta)), 1e-6);
  EXPECT_NEAR(x(kNorthing), R * std::sin(theta), 1e-6);
  EXPECT_NEAR(x(kAzimuth), theta, 1e-12);
  EXPECT_NEAR(x(kChainage), 10.0, 1e-12);
}

// Gauge is decoupled from every other state (5.58), (5.72): with zero gauge process noise the
// smoothed gauge at every epoch and the final forward estimate are the weighted mean of the prior
// and all observations: 1/P = 1/P0 + n/r, x = P (x0/P0 + sum z / r).
TEST(AbsoluteModel, GaugeIsTheClosedFormWeightedMeanWithoutProcessNoise) {
  std::vector<EpochObservations> e(50);
  AbsoluteModelParams p;
  p.process.gauge_rate_m_per_m = 0.0;
  p.gating.enabled = false;
  double sum = 0;
  for (std::size_t k = 0; k < e.size(); ++k) {
    e[k].t = GpsTime::from_ns(static_cast<int64_t>(k) * 200'000'000);
    e[k].mask = kObsGauge;
    e[k].gauge_m = 1.435 + 0.001 * std::sin(static_cast<double>(k) * 1.7);
    sum += e[k].gauge_m;
  }
  const double r = p.noise.gauge_m * p.noise.gauge_m;
  const double P0 = p.initial_sigma(kGauge) * p.initial_sigma(kGauge);
  const double x0 = e[0].gauge_m;  // initial_state_from_data takes the first reading
  const double n = static_cast<double>(e.size());
  const double P = 1.0 / (1.0 / P0 + n / r);
  const double xm = P * (x0 / P0 + sum / r);
  const SmootherResult res = smooth(e, p);
  ASSERT_TRUE(res.ok) << res.error;
  // The backward filter's diffuse prior (sigma 1 m) adds 1e-6 of one observation's information:
  // 1e-12 m level; 1e-10 m leaves room for rounding.
  for (Eigen::Index k = 0; k < res.smoothed.x.cols(); ++k) {
    EXPECT_NEAR(res.smoothed.x(kGauge, k), xm, 1e-10);
    EXPECT_NEAR(res.smoothed.sigma(kGauge, k), std::sqrt(P), 1e-10);
  }
  EXPECT_NEAR(res.forward.x(kGauge, 49), xm, 1e-12);
  EXPECT_NEAR(res.forward.sigma(kGauge, 49), std::sqrt(P), 1e-12);
}

// Smoothers on the same model: about a fixed reference trajectory the model is exactly linear,
// and the RTS smoother and the two-filter smoother must agree to rounding and to the leakage of
// the backward filter's diffuse prior, (sigma / sigma_diffuse)^2 x its offset: < 1e-5 sigma with
// the default diffuse prior (measured 7e-6 sigma worst, on the chainage at the last epoch).
TEST(AbsoluteModel, RtsAndTwoFilterSmootherAgreeOnLinearisedModel) {
  const SyntheticTrack track(200.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  const auto e = test::simulate(track, test::uniform_times(150.0, 0.2), 5, nz, truth);
  AbsoluteModelParams p = test::params_for(nz);
  p.gating.enabled = false;  // identical data in both
  const SmootherResult first = smooth(e, p);
  ASSERT_TRUE(first.ok) << first.error;
  std::vector<StateVector> ref(e.size());
  for (std::size_t k = 0; k < e.size(); ++k) ref[k] = first.smoothed.x.col(static_cast<Eigen::Index>(k));
  SmootherOptions two;
  two.reference = ref;
  const SmootherOptions rts = two;
  const SmootherResult a = smooth(e, p, two);
  const SmootherResult b = test::rts_smooth(e, p, rts);
  ASSERT_TRUE(a.ok && b.ok);
  double worst_x = 0, worst_s = 0;
  for (Eigen::Index k = 0; k < a.smoothed.x.cols(); ++k)
    for (int s = 0; s < kStateCount; ++s) {
      const double sg = a.smoothed.sigma(s, k);
      ASSERT_GT(sg, 0.0) << state_name(s);
      worst_x = std::max(worst_x, std::fabs(a.smoothed.x(s, k) - b.smoothed.x(s, k)) / sg);
      worst_s = std::max(worst_s, std::fabs(a.smoothed.sigma(s, k) - b.smoothed.sigma(s, k)) / sg);
    }
  EXPECT_LT(worst_x, 1e-4);
  EXPECT_LT(worst_s, 1e-4);
  // As an EKF (no reference) the backward filter starts with a weak prior on v, tau, kappa, n'
  // (default_backward_ekf_sigma), which the combination counts twice: a small fraction of sigma,
  // largest in the last seconds where the backward filter has little data of its own.
  // The reference start is diffuse in all but speed and odometer scale: the odometer path's
  // o' = mu v is bilinear in those two, and from a diffuse start in both the first linearisations
  // are meaningless (27 sigma off at the end of this run).
  AbsoluteModelParams p_diffuse = p;
  p_diffuse.backward_ekf_sigma = p.diffuse_sigma;
  for (int s : {static_cast<int>(kSpeed), static_cast<int>(kOdometerScale)}) p_diffuse.backward_ekf_sigma(s) = p.backward_ekf_sigma(s);
  const SmootherResult d = smooth(e, p_diffuse);
  ASSERT_TRUE(d.ok);
  double worst_leak = 0, worst_leak_inside = 0;
  for (Eigen::Index k = 0; k < first.smoothed.x.cols(); ++k)
    for (int s = 0; s < kStateCount; ++s) {
      const double rel = std::fabs(first.smoothed.x(s, k) - d.smoothed.x(s, k)) / first.smoothed.sigma(s, k);
      worst_leak = std::max(worst_leak, rel);
      if (k + 50 < first.smoothed.x.cols()) worst_leak_inside = std::max(worst_leak_inside, rel);
    }
  std::printf("EKF backward prior vs diffuse: worst %.2e sigma, %.2e sigma > 10 s before the end\n", worst_leak,
              worst_leak_inside);
  // Measured 0.052 / 0.044 sigma (the odometer scale, 10 s before the end): the two EKF runs also
  // linearise about different estimates. Products come from a pass about a reference (diffuse
  // start, exact).
  EXPECT_LT(worst_leak, 0.5);
  EXPECT_LT(worst_leak_inside, 0.1);
  // The EKF pair differs by more: the EKF's forward and backward passes linearise at different
  // estimates (and Gamma, Q depend on the estimated speed), the RTS pass only at the forward one.
  // In the last seconds the backward EKF still runs on its diffuse start, so the comparison skips
  // 5 s at both ends; inside, a fraction of sigma is the bound.
  const SmootherResult c = test::rts_smooth(e, p);
  double worst_ekf = 0;
  for (Eigen::Index k = 25; k + 25 < c.smoothed.x.cols(); ++k)
    for (int s = 0; s < kStateCount; ++s)
      worst_ekf = std::max(worst_ekf, std::fabs(first.smoothed.x(s, k) - c.smoothed.x(s, k)) / c.smoothed.sigma(s, k));
  EXPECT_LT(worst_ekf, 0.3);
}

// A track whose azimuth crosses +-pi: the backward filter starts from atan2 on the other branch
// (-3.0 rad) than a reference that ran on continuously (+3.3 rad). A second pass linearised
// about the first smoothed solution must be as good as the first, not thrown 2 pi off (it was:
// long-gps diverged by kilometres in its second iteration).
TEST(AbsoluteModel, ReferencePassSurvivesAzimuthAcrossPi) {
  const SyntheticTrack track(400.0, 3.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  const auto e = test::simulate(track, test::uniform_times(320.0, 0.2), 5, nz, truth);
  ASSERT_GT(truth.back().tau, 3.2);  // the track really crosses pi
  const AbsoluteModelParams p = test::params_for(nz);
  const SmootherResult first = smooth(e, p);
  ASSERT_TRUE(first.ok) << first.error;
  std::vector<StateVector> ref(e.size());
  for (std::size_t k = 0; k < e.size(); ++k) ref[k] = first.smoothed.x.col(static_cast<Eigen::Index>(k));
  SmootherOptions opt;
  opt.reference = ref;
  const SmootherResult second = smooth(e, p, opt);
  ASSERT_TRUE(second.ok) << second.error;
  Rms a1, a2, b2;
  for (std::size_t k = 50; k + 50 < e.size(); ++k) {
    const auto kk = static_cast<Eigen::Index>(k);
    a1.add(across(truth[k], first.smoothed.x, kk));
    a2.add(across(truth[k], second.smoothed.x, kk));
    b2.add(across(truth[k], second.backward.x, kk));
  }
  EXPECT_LT(a2.value(), 1.2 * a1.value() + 1e-4);
  EXPECT_LT(a2.value(), 0.01);  // 8 mm fixes at 1 Hz, smoothed: a few mm
  EXPECT_LT(b2.value(), 0.05);  // the backward filter alone stays on the track
}

// A run that ends standing still (the operator stops at the end of the section): the backward
// filter starts there, where neither azimuth nor curvature is observable. Its start must not
// let them run wild (it did with a fully diffuse prior: curvature of 50 /m at standstill, then
// kilometres off once the trolley "moved" again in backward time, on long-gps).
TEST(AbsoluteModel, BackwardFilterStartingAtStandstillStaysOnTrack) {
  const SyntheticTrack track(200.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  auto e = test::simulate(track, test::uniform_times(140.0, 0.2), 5, nz, truth);
  // 30 s standing at the last position: odometer constant, GPS scattering about the same point.
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  const TruthEpoch stop = truth.back();
  const estimation::EpochObservations last = e.back();
  for (int k = 1; k <= 150; ++k) {
    TruthEpoch t = stop;
    t.t_s += 0.2 * k;
    t.v = 0.0;
    truth.push_back(t);
    EpochObservations o = last;
    o.t = last.t + Duration::from_seconds(0.2 * k);
    o.mask = kObsOdometer | kObsCant | kObsGauge | kObsGradient;
    if (k % 5 == 0) {
      o.mask |= kObsPosition | kObsHeight;
      o.E_m = stop.E + nz.gps_h_m * g(rng), o.N_m = stop.N + nz.gps_h_m * g(rng), o.H_m = stop.H + nz.gps_v_m * g(rng);
    }
    o.odometer_m = last.odometer_m + nz.odometer_m * g(rng);
    o.beta_rad = stop.beta + nz.beta_rad * g(rng);
    o.gauge_m = stop.gauge + nz.gauge_m * g(rng);
    o.alpha_rad = stop.alpha - nz.gradient_offset_rad + nz.alpha_rad * g(rng);
    e.push_back(o);
  }
  const SmootherResult r = smooth(e, test::params_for(nz));
  ASSERT_TRUE(r.ok) << r.error;
  Rms back, fwd, sm;
  double worst_kappa = 0;
  for (std::size_t k = 50; k + 10 < e.size(); ++k) {
    const auto kk = static_cast<Eigen::Index>(k);
    back.add(across(truth[k], r.backward.x, kk));
    fwd.add(across(truth[k], r.forward.x, kk));
    sm.add(across(truth[k], r.smoothed.x, kk));
    worst_kappa = std::max(worst_kappa, std::fabs(r.backward.x(kCurvature, kk)));
  }
  EXPECT_LT(worst_kappa, 0.01);  // the track's sharpest curve is 1/500 m
  // The backward filter alone stays on the track: a few cm like the forward filter alone (which
  // here also digests an instantaneous stop from 1.2 m/s), against 2.7 m before the fix.
  EXPECT_LT(back.value(), 0.05) << "forward " << fwd.value();
  EXPECT_LT(sm.value(), 0.01);
}

// Wheel curvature as an observation (kObsCurvature): a wrong fix of 35 mm across the track for
// 20 s is followed by the GPS-only smoother (a 35 mm slew over 30 m is a legitimate track shape
// to it), so its residuals stay small and nothing finds it. With the wheels' plan shape the
// smoothed track cannot follow: the residuals show the stretch, detect_wrong_fixes flags it, and
// the smoother without it is back on the track (the pipeline's loop, processing/pipeline).
TEST(AbsoluteModel, WheelCurvatureExposesAWrongFix) {
  const SyntheticTrack track(400.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  auto e = test::simulate(track, test::uniform_times(300.0, 0.2), 5, nz, truth);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  auto in_stretch = [&](std::size_t k) { return truth[k].t_s >= 150.0 && truth[k].t_s < 170.0; };
  auto with_kappa = e;
  for (std::size_t k = 0; k < e.size(); ++k) {
    const double tau = truth[k].tau;
    if ((e[k].mask & kObsPosition) && in_stretch(k)) {
      // 35 mm to the right of the track (right normal of azimuth tau: (cos tau, -sin tau)).
      for (auto* o : {&e[k], &with_kappa[k]}) o->E_m += 0.035 * std::cos(tau), o->N_m -= 0.035 * std::sin(tau);
    }
    with_kappa[k].mask |= kObsCurvature;
    with_kappa[k].kappa_per_m = truth[k].kappa + 5e-5 * g(rng);  // the wheels' noise after bias removal
  }
  AbsoluteModelParams p = test::params_for(nz);
  // The pipeline feeds 50 Hz at 2e-4 /m; these epochs are 5 Hz, at 1e-4 /m about half the
  // information per second (at the full 6.3e-5 the plan is so rigid that the fixes 15-20 s after
  // the excluded stretch show residuals too and go with it).
  p.noise.curvature_per_m = 1e-4;
  auto suspects = [&](const std::vector<EpochObservations>& obs, const SmootherResult& r, std::size_t& inside) {
    std::vector<GpsResidual> res;
    std::vector<std::size_t> at;
    for (std::size_t k = 0; k < obs.size(); ++k) {
      if (!(obs[k].mask & kObsPosition)) continue;
      const auto kk = static_cast<Eigen::Index>(k);
      res.push_back({truth[k].t_s, obs[k].E_m - r.smoothed.x(kEasting, kk), obs[k].N_m - r.smoothed.x(kNorthing, kk),
                     obs[k].H_m - r.smoothed.x(kHeight, kk), nz.gps_h_m, nz.gps_v_m, true, r.smoothed.x(kAzimuth, kk)});
      at.push_back(k);
    }
    const WrongFixResult w = detect_wrong_fixes(res, {});
    inside = 0;
    std::vector<std::size_t> flagged;
    for (std::size_t i = 0; i < res.size(); ++i)
      if (w.suspect[i]) flagged.push_back(at[i]), inside += in_stretch(at[i]) ? 1 : 0;
    return flagged;
  };
  const SmootherResult a = smooth(e, p);
  ASSERT_TRUE(a.ok);
  std::size_t inside_a = 0, inside_b = 0;
  suspects(e, a, inside_a);
  EXPECT_LE(inside_a, 5u) << "GPS only: the stretch hides in the smoothed track";
  // As the pipeline does it: detection smoothings with the fixes de-weighted 3x (the wheels
  // shape the track), the second without the first one's suspects; then the final smoothing at
  // full weight without the suspects.
  auto deweighted = with_kappa;
  for (auto& o : deweighted) o.var_E_m2 *= 9, o.var_N_m2 *= 9, o.var_H_m2 *= 9;
  std::vector<std::size_t> flagged;
  SmootherResult b;
  for (int round = 0; round < 2; ++round) {
    auto d = deweighted;
    for (std::size_t k : flagged) d[k].mask &= static_cast<uint8_t>(~(kObsPosition | kObsHeight));
    b = smooth(d, p);
    ASSERT_TRUE(b.ok);
    flagged = suspects(deweighted, b, inside_b);
  }
  EXPECT_GE(inside_b, 15u) << "of 20 fixes";
  // Good fixes may go with it, but only next to the stretch (the test's window, 5 s, and the
  // widening by one epoch): losing them costs little, losing fixes elsewhere would.
  std::size_t far = 0;
  std::string far_t;
  for (std::size_t k : flagged) {
    far += (truth[k].t_s < 140.0 || truth[k].t_s >= 180.0) ? 1 : 0;
    far_t += std::to_string(truth[k].t_s) + " ";
  }
  EXPECT_EQ(far, 0u) << "of " << flagged.size() << " flagged: " << far_t;
  for (std::size_t k : flagged) with_kappa[k].mask &= static_cast<uint8_t>(~(kObsPosition | kObsHeight));
  const SmootherResult c = smooth(with_kappa, p);
  ASSERT_TRUE(c.ok);
  Rms in_a, in_c;
  for (std::size_t k = 0; k < e.size(); ++k) {
    if (!in_stretch(k)) continue;
    const auto kk = static_cast<Eigen::Index>(k);
    in_a.add(across(truth[k], a.smoothed.x, kk));
    in_c.add(across(truth[k], c.smoothed.x, kk));
  }
  EXPECT_GT(in_a.value(), 0.015);  // GPS only: pulled most of the way
  EXPECT_LT(in_c.value(), 0.3 * in_a.value());
  EXPECT_GT(b.forward_stats.used[group_index(kObsCurvature)], e.size() / 2);  // the curvature group is counted
}

// The wheels' curvature with a bias that walks (dirt: 1e-5 /m per sqrt(m)) from 1e-3 /m (a radius
// ratio calibrated 1.4e-3 wrong), and a 30 s GPS outage: the bias state follows the walk where
// there are fixes and carries it through the outage, the curvature state is the track's, and the
// wheels bridge the outage.
TEST(AbsoluteModel, WheelCurvatureBiasIsAState) {
  const SyntheticTrack track(400.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  auto e = test::simulate(track, test::uniform_times(320.0, 0.2), 5, nz, truth);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> bias(e.size());
  double b = 1e-3;
  auto in_outage = [&](std::size_t k) { return truth[k].t_s >= 150.0 && truth[k].t_s < 180.0; };
  for (std::size_t k = 0; k < e.size(); ++k) {
    if (k > 0) b += 1e-5 * std::sqrt(truth[k].l - truth[k - 1].l) * g(rng);
    bias[k] = b;
    e[k].mask |= kObsCurvature;
    e[k].kappa_per_m = truth[k].kappa + b + 5e-5 * g(rng);
    if (in_outage(k)) e[k].mask &= static_cast<uint8_t>(~(kObsPosition | kObsHeight));
  }
  AbsoluteModelParams p = test::params_for(nz);
  p.noise.curvature_per_m = 1e-4;
  const SmootherResult r = smooth(e, p);
  ASSERT_TRUE(r.ok) << r.error;
  Rms bias_err, kappa_err, out_across;
  int inside = 0, total = 0;
  for (std::size_t k = 50; k + 50 < e.size(); ++k) {
    const auto kk = static_cast<Eigen::Index>(k);
    const double err = r.smoothed.x(kCurvatureBias, kk) - bias[k];
    bias_err.add(err);
    kappa_err.add(r.smoothed.x(kCurvature, kk) - truth[k].kappa);
    ++total;
    if (std::fabs(err) <= 3.0 * r.smoothed.sigma(kCurvatureBias, kk)) ++inside;
    if (in_outage(k)) out_across.add(across(truth[k], r.smoothed.x, kk));
  }
  std::printf("bias error RMS %.3g /m, curvature error RMS %.3g /m, across in the outage %.2f mm\n", bias_err.value(),
              kappa_err.value(), 1e3 * out_across.value());
  // 1 Hz fixes at 8 mm fix the bias over about 35 m, in which it walks by 6e-5: a few 1e-5, against
  // the 1e-3 the wheels read. The curvature state is the track's to the wheels' own noise (5e-5
  // per reading) and the circle model's error on the clothoids: a tenth of the bias it would
  // otherwise carry.
  EXPECT_LT(bias_err.value(), 5e-5);
  EXPECT_LT(kappa_err.value(), 1e-4);
  EXPECT_GT(static_cast<double>(inside) / total, 0.95) << inside << " of " << total;
  // In the middle of the outage the nearest fix is 18 m away, over which the bias walks by 4e-5
  // at 1 sigma: 0.5 x 4e-5 x 18^2 = 7 mm at the middle, less towards the ends (a fixed 1e-3
  // would bend the plan by 160 mm).
  EXPECT_LT(out_across.value(), 0.010);
  EXPECT_EQ(r.forward_stats.rejected[group_index(kObsCurvature)], 0u);  // a bias the model cannot follow is gated
}

// Synthetic truth: the smoother beats the forward filter and the raw observations, and its errors
// are consistent with its sigma.
TEST(AbsoluteModel, SmootherIsAccurateAndConsistentOnSyntheticTrack) {
  const SyntheticTrack track(400.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  const auto e = test::simulate(track, test::uniform_times(320.0, 0.2), 5, nz, truth);
  const AbsoluteModelParams p = test::params_for(nz);
  const SmootherResult r = smooth(e, p);
  ASSERT_TRUE(r.ok) << r.error;
  Rms at_f, at_s, at_raw, h_f, h_s, b_f, b_s, g_s;
  int inside = 0, total = 0;
  // Skip 10 s at both ends (start-up transients of the filters).
  for (std::size_t k = 50; k + 50 < e.size(); ++k) {
    const auto kk = static_cast<Eigen::Index>(k);
    const TruthEpoch& t = truth[k];
    at_f.add(across(t, r.forward.x, kk));
    at_s.add(across(t, r.smoothed.x, kk));
    if (e[k].mask & kObsPosition) at_raw.add((e[k].E_m - t.E) * std::cos(t.tau) - (e[k].N_m - t.N) * std::sin(t.tau));
    h_f.add(r.forward.x(kHeight, kk) - t.H);
    h_s.add(r.smoothed.x(kHeight, kk) - t.H);
    b_f.add(r.forward.x(kCantAngle, kk) - t.beta);
    b_s.add(r.smoothed.x(kCantAngle, kk) - t.beta);
    g_s.add(r.smoothed.x(kGauge, kk) - t.gauge);
    for (int s : {kEasting, kNorthing, kHeight, kCantAngle, kGauge, kGradient}) {
      ++total;
      if (std::fabs(r.smoothed.x(s, kk) - truth_value(t, s)) <= 3.0 * r.smoothed.sigma(s, kk)) ++inside;
    }
  }
  EXPECT_LT(at_s.value(), at_f.value());
  EXPECT_LT(at_s.value(), 0.5 * at_raw.value());  // filtering must gain over single fixes
  EXPECT_LT(h_s.value(), h_f.value());
  EXPECT_LT(b_s.value(), b_f.value());
  EXPECT_LT(g_s.value(), nz.gauge_m);
  // 3 sigma holds for 99.7 % of Gaussian errors; model errors on clothoids (the circle model's
  // approximation) are allowed a few per cent.
  EXPECT_GT(static_cast<double>(inside) / total, 0.95) << inside << " of " << total;
  // Odometer scale and gradient offset are observable with GPS.
  const auto mid = static_cast<Eigen::Index>(e.size() / 2);
  EXPECT_NEAR(r.smoothed.x(kOdometerScale, mid), nz.odometer_scale, 3 * r.smoothed.sigma(kOdometerScale, mid) + 1e-5);
  EXPECT_NEAR(r.smoothed.x(kGradientOffset, mid), nz.gradient_offset_rad,
              3 * r.smoothed.sigma(kGradientOffset, mid) + 1e-4);
  EXPECT_EQ(r.forward_stats.epochs, e.size());
  EXPECT_EQ(r.combination_failures, 0u);
}

// A 60 s outage 1.8 km into a run (a bridge): the odometer bridges it along-track. With the
// thesis's (5.67), l_odo = l0 + mu (l - l0), mu's walk over the outage rescaled all 1.8 km rolled
// so far (1e-3 per sqrt(s) of walk: metres), and the smoothed chainage in the outage was off by
// decimetres; with the odometer path state o' = mu v only the metres rolled in the outage count.
TEST(AbsoluteModel, OdometerBridgesAnOutageFarFromTheStart) {
  const SyntheticTrack track(2500.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  auto e = test::simulate(track, test::uniform_times(2000.0, 0.2), 5, nz, truth);
  auto in_outage = [&](std::size_t k) { return truth[k].t_s >= 1500.0 && truth[k].t_s < 1560.0; };
  for (std::size_t k = 0; k < e.size(); ++k)
    if (in_outage(k)) e[k].mask &= static_cast<uint8_t>(~(kObsPosition | kObsHeight));
  SmootherOptions cov;
  cov.store_covariance = true;
  const SmootherResult r = smooth(e, test::params_for(nz), cov);
  ASSERT_TRUE(r.ok) << r.error;
  Rms along, along_fwd;
  double worst_sigma = 0;
  for (std::size_t k = 0; k < e.size(); ++k) {
    if (!in_outage(k)) continue;
    const auto kk = static_cast<Eigen::Index>(k);
    const double st = std::sin(truth[k].tau), ct = std::cos(truth[k].tau);
    along.add((r.smoothed.x(kEasting, kk) - truth[k].E) * st + (r.smoothed.x(kNorthing, kk) - truth[k].N) * ct);
    along_fwd.add((r.forward.x(kEasting, kk) - truth[k].E) * st + (r.forward.x(kNorthing, kk) - truth[k].N) * ct);
    const StateMatrix& C = r.smoothed_covariance[k];
    const double var_along = st * st * C(kEasting, kEasting) + 2 * st * ct * C(kEasting, kNorthing) + ct * ct * C(kNorthing, kNorthing);
    worst_sigma = std::max(worst_sigma, std::sqrt(var_along));
  }
  std::printf("along-track in the outage: smoother %.1f mm, forward %.1f mm RMS; smoothed sigma up to %.1f mm\n",
              1e3 * along.value(), 1e3 * along_fwd.value(), 1e3 * worst_sigma);
  // Measured: smoother 10 mm RMS with a sigma of up to 13 mm, forward 13 mm (with Table 6-3's
  // nu = 1e-3: 6 mm with a sigma of 58 mm, forward 0.12 m). The bounds are 2-3 x those; the old
  // model's rescaled 1.8 km shows as decimetres.
  EXPECT_LT(along.value(), 0.03);
  EXPECT_LT(along_fwd.value(), 0.04);
  EXPECT_LT(worst_sigma, 0.04);
}

// A GPS outage is bridged by odometer and inclinations: sigma grows honestly inside it, the
// errors stay within it, and the gap is marked.
TEST(AbsoluteModel, GpsOutageIsBridgedWithGrowingSigma) {
  const SyntheticTrack track(400.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  auto e = test::simulate(track, test::uniform_times(320.0, 0.2), 5, nz, truth);
  const double t_out0 = 100.0, t_out1 = 160.0;  // 60 s tunnel, ~72 m
  for (std::size_t k = 0; k < e.size(); ++k)
    if (truth[k].t_s > t_out0 && truth[k].t_s < t_out1) e[k].mask &= static_cast<uint8_t>(~(kObsPosition | kObsHeight));
  const SmootherResult r = smooth(e, test::params_for(nz));
  ASSERT_TRUE(r.ok);
  auto idx = [&](double t) { return static_cast<Eigen::Index>(std::lround(t / 0.2)); };
  const Eigen::Index before = idx(90.0), middle = idx(130.0), late = idx(159.0);
  EXPECT_GT(r.smoothed.sigma(kEasting, middle), 3.0 * r.smoothed.sigma(kEasting, before));
  EXPECT_GT(r.forward.sigma(kNorthing, late), r.forward.sigma(kNorthing, middle));
  EXPECT_GT(r.forward.sigma(kHeight, late), r.forward.sigma(kHeight, middle));
  // The gap at mid-outage: to the nearer of the last fix before and the first fix after it.
  double last_fix = -1, next_fix = -1;
  for (std::size_t k = 0; k < e.size(); ++k)
    if (e[k].mask & kObsPosition) {
      if (truth[k].t_s <= 130.0) last_fix = truth[k].t_s;
      else if (next_fix < 0) next_fix = truth[k].t_s;
    }
  EXPECT_NEAR(r.position_gap_s(middle), std::min(truth[static_cast<std::size_t>(middle)].t_s - last_fix,
                                                 next_fix - truth[static_cast<std::size_t>(middle)].t_s), 1e-5);
  EXPECT_GT(r.position_gap_s(middle), 29.0);
  EXPECT_EQ(r.position_gap_s(before), 0.0);
  int inside = 0, total = 0;
  for (Eigen::Index k = idx(t_out0); k < idx(t_out1); ++k) {
    const TruthEpoch& t = truth[static_cast<std::size_t>(k)];
    for (int s : {kEasting, kNorthing, kHeight}) {
      ++total;
      if (std::fabs(r.smoothed.x(s, k) - truth_value(t, s)) <= 3.0 * r.smoothed.sigma(s, k)) ++inside;
    }
  }
  EXPECT_GT(static_cast<double>(inside) / total, 0.95);
}

// Innovation gating: a 1 m blunder in one fix is rejected, counted, and does not move the track.
TEST(AbsoluteModel, GatingRejectsAndCountsGpsBlunder) {
  const SyntheticTrack track(200.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  auto e = test::simulate(track, test::uniform_times(150.0, 0.2), 5, nz, truth);
  const std::size_t bad = 400;  // t = 80 s, a GPS epoch (400 % 5 == 0)
  ASSERT_TRUE(e[bad].mask & kObsPosition);
  e[bad].E_m += 1.0;
  const SmootherResult r = smooth(e, test::params_for(nz));
  ASSERT_TRUE(r.ok);
  EXPECT_GE(r.forward_stats.rejected[0], 1u);
  EXPECT_TRUE(r.forward_rejected[bad] & kObsPosition);
  EXPECT_TRUE(r.backward_rejected[bad] & kObsPosition);
  EXPECT_LT(std::fabs(r.smoothed.x(kEasting, static_cast<Eigen::Index>(bad)) - truth[bad].E), 0.02);
  // Without gating the blunder pulls the estimate.
  AbsoluteModelParams p = test::params_for(nz);
  p.gating.enabled = false;
  const SmootherResult u = smooth(e, p);
  EXPECT_GT(std::fabs(u.smoothed.x(kEasting, static_cast<Eigen::Index>(bad)) - truth[bad].E), 0.05);
  EXPECT_EQ(u.forward_stats.total_rejected(), 0u);
}

// (5.4.3): held parameters stay at their value with zero sigma.
TEST(AbsoluteModel, HeldOdometerScaleAndGradientOffsetStayFixed) {
  const SyntheticTrack track(200.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  const auto e = test::simulate(track, test::uniform_times(150.0, 0.2), 5, nz, truth);
  AbsoluteModelParams p = test::params_for(nz);
  p.fix_odometer_scale = true;
  p.odometer_scale = nz.odometer_scale;
  p.fix_gradient_offset = true;
  p.gradient_offset_rad = nz.gradient_offset_rad;
  for (test::SmootherKind kind : {test::SmootherKind::TwoFilter, test::SmootherKind::Rts}) {
    const SmootherResult r = test::smooth_by(kind, e, p);
    ASSERT_TRUE(r.ok);
    for (Eigen::Index k = 0; k < r.smoothed.x.cols(); ++k) {
      ASSERT_EQ(r.smoothed.x(kOdometerScale, k), nz.odometer_scale);
      ASSERT_EQ(r.smoothed.sigma(kOdometerScale, k), 0.0);
      ASSERT_EQ(r.forward.x(kGradientOffset, k), nz.gradient_offset_rad);
      ASSERT_EQ(r.smoothed.sigma(kGradientOffset, k), 0.0);
      ASSERT_TRUE(std::isfinite(r.smoothed.x(kEasting, k)));
    }
  }
}

// Variable epoch intervals (0.1 .. 0.4 s) with GPS at irregular epochs: still consistent.
TEST(AbsoluteModel, VariableIntervalsStayConsistent) {
  const SyntheticTrack track(300.0);
  const SimNoise nz;
  std::vector<double> times;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.1, 0.4);
  for (double t = 0; t < 230.0; t += u(rng)) times.push_back(t);
  std::vector<TruthEpoch> truth;
  const auto e = test::simulate(track, times, 4, nz, truth);
  const SmootherResult r = smooth(e, test::params_for(nz));
  ASSERT_TRUE(r.ok);
  int inside = 0, total = 0;
  for (std::size_t k = 40; k + 40 < e.size(); ++k)
    for (int s : {kEasting, kNorthing, kHeight, kCantAngle, kGauge}) {
      ++total;
      const auto kk = static_cast<Eigen::Index>(k);
      if (std::fabs(r.smoothed.x(s, kk) - truth_value(truth[k], s)) <= 3.0 * r.smoothed.sigma(s, kk)) ++inside;
    }
  EXPECT_GT(static_cast<double>(inside) / total, 0.95);
}

TEST(AbsoluteModel, RejectsDecreasingTimesAndEmptyInput) {
  std::vector<EpochObservations> e(3);
  e[0].t = GpsTime::from_ns(10);
  e[1].t = GpsTime::from_ns(5);
  e[2].t = GpsTime::from_ns(20);
  const SmootherResult r = smooth(e, {});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("index 1"), std::string::npos);
  EXPECT_FALSE(smooth(std::span<const EpochObservations>{}, {}).ok);
}

// Innovation statistics (FilterStats::innovation): on data whose noise matches the filter's R the
// normalised innovations have RMS near 1; with the data's noise doubled (R unchanged) it rises.
TEST(AbsoluteModel, InnovationStatisticsReflectTheNoiseModel) {
  const SyntheticTrack track(400.0);
  const SimNoise nz;
  auto run = [&](double factor) {
    SimNoise data = nz;
    for (double* s : {&data.gps_h_m, &data.gps_v_m, &data.odometer_m, &data.beta_rad, &data.gauge_m, &data.alpha_rad})
      *s *= factor;
    std::vector<TruthEpoch> truth;
    auto e = test::simulate(track, test::uniform_times(320.0, 0.2), 5, data, truth);
    for (auto& o : e)  // the filter keeps the nominal GPS covariance
      if (o.mask & kObsPosition) o.var_E_m2 = o.var_N_m2 = nz.gps_h_m * nz.gps_h_m, o.var_H_m2 = nz.gps_v_m * nz.gps_v_m;
    // Table 6-3's a_t (0.01 m/s^2): this truth's speed varies by 8e-3 m/s^2 at most, and the
    // default 0.1 (made for 0.2 m/s^2 starts and stops) would inflate S by the process noise.
    AbsoluteModelParams p = test::params_for(nz);
    p.process.tangential_accel_m_s2 = 0.01;
    const SmootherResult r = smooth(e, p);
    EXPECT_TRUE(r.ok);
    return r;
  };
  const SmootherResult ok = run(1.0), noisy = run(2.0);
  for (const FilterStats* s : {&ok.forward_stats, &ok.backward_stats}) {
    for (int g : {0, 2, 3, 4, 5}) {
      const InnovationStats& in = s->innovation[g];
      EXPECT_EQ(in.count, s->used[g]) << g;  // every accepted observation, none forced here
      EXPECT_GT(in.count, 300u) << g;
      // A bias would show in the mean: sampling sd 1 / sqrt(n) <= 0.025 for n >= 1600, 0.1 is
      // 4 sd (the position block has no mean z: 0).
      EXPECT_LT(std::fabs(in.mean_z()), 0.1) << g;
    }
    EXPECT_EQ(s->innovation[1].count, 0u);  // the height rides in the position block here
    EXPECT_DOUBLE_EQ(s->innovation[0].sum_z, 0.0);
    // Near 1 where R dominates S (position, cant, gradient). Sampling sd of the RMS ~ 1 / sqrt(2 n
    // dof): <= 0.02. Below 1 by the share of S that comes from the process noise (Table 6-3),
    // which this smooth truth does not exercise: measured 0.92, 0.98, 0.86. Bounds 0.8 .. 1.1.
    for (int g : {0, 3, 5}) {
      EXPECT_GT(s->innovation[g].rms(), 0.8) << g;
      EXPECT_LT(s->innovation[g].rms(), 1.1) << g;
    }
    // Odometer and gauge: S is dominated by the process noise of chainage and gauge (the smooth
    // truth moves far less than Q allows), so their RMS is well below 1 (measured 0.16, 0.57) --
    // still it may not exceed 1 with correct noise.
    EXPECT_LT(s->innovation[2].rms(), 1.0);
    EXPECT_LT(s->innovation[4].rms(), 1.0);
  }
  // Doubled noise: the RMS would double where R dominates S; gating cuts the tails, measured
  // ratios 1.6 .. 1.95. At least 1.4 x for every group, forward and backward.
  for (int g : {0, 2, 3, 4, 5}) {
    EXPECT_GT(noisy.forward_stats.innovation[g].rms(), 1.4 * ok.forward_stats.innovation[g].rms()) << g;
    EXPECT_GT(noisy.backward_stats.innovation[g].rms(), 1.4 * ok.backward_stats.innovation[g].rms()) << g;
  }
  EXPECT_GT(noisy.forward_stats.innovation[3].rms(), 1.3);  // cant: clearly above 1
  // Sums add up over passes.
  InnovationStats both = ok.forward_stats.innovation[3];
  both += noisy.forward_stats.innovation[3];
  EXPECT_EQ(both.count, ok.forward_stats.innovation[3].count + noisy.forward_stats.innovation[3].count);
  EXPECT_NEAR(both.mean_d2_per_dof(),
              (ok.forward_stats.innovation[3].sum_d2_per_dof + noisy.forward_stats.innovation[3].sum_d2_per_dof) /
                  static_cast<double>(both.count),
              1e-12);
}

// A height without a position is its own scalar group with a normalised innovation.
TEST(AbsoluteModel, HeightAloneHasItsOwnInnovationStatistics) {
  const SyntheticTrack track(200.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  auto e = test::simulate(track, test::uniform_times(100.0, 0.2), 5, nz, truth);
  std::size_t heights = 0;
  for (auto& o : e)
    if ((o.mask & kObsPosition) && (heights++ % 2 == 1)) o.mask &= static_cast<uint8_t>(~kObsPosition);  // H only
  const SmootherResult r = smooth(e, test::params_for(nz));
  ASSERT_TRUE(r.ok);
  const InnovationStats& h = r.forward_stats.innovation[1];
  EXPECT_GT(h.count, 40u);
  EXPECT_EQ(h.count + r.forward_stats.innovation[0].count, r.forward_stats.used[1]);
  EXPECT_NE(h.sum_z, 0.0);
  // For a scalar group d2 = z^2, so rms >= |mean z|; and the RMS is a plausible figure.
  EXPECT_GE(h.rms(), std::fabs(h.mean_z()));
  EXPECT_GT(h.rms(), 0.3);
  EXPECT_LT(h.rms(), 2.0);
}


// ---- equivalence with a plain dense evaluation ---------------------------------------------------
//
// The filters' kernels exploit structure (the uncoupled gauge, the sparsity of Phi and Gamma,
// upper-triangle Joseph updates, padded strides, FMA contraction, reordered sums). The reference
// below evaluates the same equations in the plainest way, on dense 15 x 15 Eigen matrices: EKF
// prediction x = f(x), P = Phi P Phi^T + Gamma Q Gamma^T, (5.30); backward prediction by one
// Newton step on f with Phi^-1 from a dense inverse, P = Phi^-1 (P + Gamma Q Gamma^T) Phi^-T;
// Joseph updates (5.29) with the GPS block as ONE joint 3-dimensional update (the filter
// decorrelates it into scalars: the same equations, other rounding); the two-filter combination
// with Eigen's LLT. Gating is off (the reference has none) and nothing is held.
namespace dense {

using Mat = StateMatrix;
using Vec = StateVector;

struct Step {
  Vec f;
  Mat Phi;
  Mat GQG;  // Gamma Q Gamma^T
};

Step linearise(const Vec& x, double dt, const AbsoluteModelParams& p) {
  const double v = x(kSpeed), tau = x(kAzimuth), kap = x(kCurvature), np = x(kCantRate), al = x(kGradient);
  const double st = std::sin(tau), ct = std::cos(tau), sa = std::sin(al), ca = std::cos(al);
  const double dt2 = dt * dt, dt3 = dt2 * dt, vdt = v * dt;
  Step s;
  s.f = x;
  s.f(kEasting) += v * st * dt + 0.5 * v * v * kap * ct * dt2;
  s.f(kNorthing) += v * ct * dt - 0.5 * v * v * kap * st * dt2;
  s.f(kChainage) += vdt;
  s.f(kAzimuth) += kap * vdt;
  s.f(kCantAngle) += np * vdt;
  s.f(kHeight) += v * sa * dt;
  s.f(kOdometerPath) += x(kOdometerScale) * vdt;
  Mat& F = s.Phi;
  F.setIdentity();
  F(kEasting, kSpeed) = st * dt + v * kap * ct * dt2;
  F(kEasting, kAzimuth) = v * ct * dt - 0.5 * v * v * kap * st * dt2;
  F(kEasting, kCurvature) = 0.5 * v * v * ct * dt2;
  F(kNorthing, kSpeed) = ct * dt - v * kap * st * dt2;
  F(kNorthing, kAzimuth) = -v * st * dt - 0.5 * v * v * kap * ct * dt2;
  F(kNorthing, kCurvature) = -0.5 * v * v * st * dt2;
  F(kChainage, kSpeed) = dt;
  F(kAzimuth, kSpeed) = kap * dt;
  F(kAzimuth, kCurvature) = vdt;
  F(kCantAngle, kSpeed) = np * dt;
  F(kCantAngle, kCantRate) = vdt;
  F(kHeight, kSpeed) = sa * dt;
  F(kHeight, kGradient) = v * ca * dt;
  F(kOdometerPath, kSpeed) = x(kOdometerScale) * dt;
  F(kOdometerPath, kOdometerScale) = vdt;
  Eigen::Matrix<double, kStateCount, 8> G = Eigen::Matrix<double, kStateCount, 8>::Zero();
  G(kEasting, 0) = 0.5 * st * dt2, G(kNorthing, 0) = 0.5 * ct * dt2, G(kChainage, 0) = 0.5 * dt2;
  G(kSpeed, 0) = dt, G(kAzimuth, 0) = 0.5 * kap * dt2, G(kHeight, 0) = 0.5 * sa * dt2;
  G(kOdometerPath, 0) = 0.5 * x(kOdometerScale) * dt2;
  G(kEasting, 1) = ct * v * v * v * dt3 / 6.0, G(kNorthing, 1) = -st * v * v * v * dt3 / 6.0;
  G(kAzimuth, 1) = 0.5 * v * v * dt2, G(kCurvature, 1) = vdt;
  G(kCantAngle, 2) = 0.5 * v * v * dt2, G(kCantRate, 2) = vdt;
  G(kOdometerScale, 3) = vdt, G(kOdometerPath, 3) = 0.5 * v * v * dt2;
  G(kGauge, 4) = vdt;
  G(kHeight, 5) = 0.5 * v * v * ca * dt2, G(kGradient, 5) = vdt;
  G(kGradientOffset, 6) = vdt;
  G(kCurvatureBias, 7) = 1.0;
  const ProcessNoise& q = p.process;
  const double scale = p.reference_interval_s / std::fabs(dt);
  Eigen::Matrix<double, 8, 1> Q;
  Q << q.tangential_accel_m_s2, q.curvature_rate_per_m2, q.cant_second_derivative_rad_m2,
      q.odometer_scale_rate_per_m, q.gauge_rate_m_per_m, q.vertical_curvature_per_m, q.gradient_offset_rate_rad_m, 0.0;
  Q = Q.cwiseProduct(Q) * scale;
  Q(7) = q.curvature_bias_per_m_sqrt_m * q.curvature_bias_per_m_sqrt_m * std::fabs(vdt);
  s.GQG = G * Q.asDiagonal() * G.transpose();
  return s;
}

void symmetrise(Mat& P) { P = (0.5 * (P + P.transpose())).eval(); }

// Joseph form (5.29) of an m-dimensional linear(ised) observation z = H x + noise(R).
template <int m>
void joseph(Vec& x, Mat& P, const Eigen::Matrix<double, m, kStateCount>& H, const Eigen::Matrix<double, m, 1>& nu,
            const Eigen::Matrix<double, m, m>& R) {
  const Eigen::Matrix<double, m, m> S = H * P * H.transpose() + R;
  const Eigen::Matrix<double, kStateCount, m> K = P * H.transpose() * S.inverse();
  x += K * nu;
  const Mat IKH = Mat::Identity() - K * H;
  P = IKH * P * IKH.transpose() + K * R * K.transpose();
  symmetrise(P);
}

void scalar(Vec& x, Mat& P, std::initializer_list<std::pair<int, double>> h, double nu, double sigma) {
  Eigen::Matrix<double, 1, kStateCount> H = Eigen::Matrix<double, 1, kStateCount>::Zero();
  for (const auto& [i, v] : h) H(i) = v;
  joseph<1>(x, P, H, Eigen::Matrix<double, 1, 1>(nu), Eigen::Matrix<double, 1, 1>(sigma * sigma));
}

// Every observation is linear in the state: no linearisation reference is needed here.
void update(Vec& x, Mat& P, const EpochObservations& o, const AbsoluteModelParams& p, double l0) {
  if (o.mask & kObsPosition) {  // E, N, H jointly with (5.74) (the test data has all three)
    Eigen::Matrix<double, 3, kStateCount> H = Eigen::Matrix<double, 3, kStateCount>::Zero();
    H(0, kEasting) = H(1, kNorthing) = H(2, kHeight) = 1.0;
    Eigen::Matrix3d R;
    R << o.var_E_m2, o.cov_EN_m2, o.cov_EH_m2, o.cov_EN_m2, o.var_N_m2, o.cov_NH_m2, o.cov_EH_m2, o.cov_NH_m2, o.var_H_m2;
    const Eigen::Vector3d nu(o.E_m - x(kEasting), o.N_m - x(kNorthing), o.H_m - x(kHeight));
    joseph<3>(x, P, H, nu, R);
  }
  auto sg = [](double given, double dflt) { return given > 0 ? given : dflt; };
  if (o.mask & kObsOdometer)  // l_odo = l0 + o, linear (no reference needed)
    scalar(x, P, {{kOdometerPath, 1.0}}, o.odometer_m - l0 - x(kOdometerPath), sg(o.sigma_odometer_m, p.noise.odometer_m));
  if (o.mask & kObsCant)
    scalar(x, P, {{kCantAngle, 1.0}}, o.beta_rad - x(kCantAngle), sg(o.sigma_beta_rad, p.noise.beta_rad));
  if (o.mask & kObsGauge) scalar(x, P, {{kGauge, 1.0}}, o.gauge_m - x(kGauge), sg(o.sigma_gauge_m, p.noise.gauge_m));
  if (o.mask & kObsCurvature)
    scalar(x, P, {{kCurvature, 1.0}, {kCurvatureBias, 1.0}}, o.kappa_per_m - x(kCurvature) - x(kCurvatureBias),
           sg(o.sigma_kappa_per_m, p.noise.curvature_per_m));
  if (o.mask & kObsGradient)
    scalar(x, P, {{kGradient, 1.0}, {kGradientOffset, -1.0}}, o.alpha_rad - x(kGradient) + x(kGradientOffset),
           sg(o.sigma_alpha_rad, p.noise.gradient_rad));
}

Mat prior(const StateSigma& s) { return s.cwiseProduct(s).asDiagonal(); }
Vec sigma(const Mat& P) { return P.diagonal().cwiseMax(0.0).cwiseSqrt(); }

struct Result {
  Estimates forward, backward, smoothed;
};

Vec wrapped(Vec d) {
  d(kAzimuth) = std::remainder(d(kAzimuth), 2.0 * M_PI);
  return d;
}

// ref: empty for the EKF, else one linearisation state per epoch (a linearised Kalman filter:
// x = f(ref) + Phi (x - ref) forward, ref + Phi^-1 (x - f(ref)) backward, diffuse backward prior).
Result smooth(const std::vector<EpochObservations>& e, const AbsoluteModelParams& p, const Vec& x0f, const Vec& x0b,
              double l0, const std::vector<Vec>& ref = {}) {
  const bool lin = !ref.empty();
  const auto n = static_cast<Eigen::Index>(e.size());
  Result r;
  for (Estimates* est : {&r.forward, &r.backward, &r.smoothed}) est->x.resize(kStateCount, n), est->sigma.resize(kStateCount, n);
  std::vector<Vec> xb_pred(e.size());
  std::vector<Mat> Pb_pred(e.size());
  Vec x = x0b;
  Mat P = prior(lin ? p.diffuse_sigma : p.backward_ekf_sigma);
  for (Eigen::Index k = n; k-- > 0;) {
    const auto ku = static_cast<std::size_t>(k);
    if (k + 1 < n && lin) {
      const Step s = linearise(ref[ku], (e[ku + 1].t - e[ku].t).seconds(), p);
      const Mat Pi = s.Phi.inverse();
      x = ref[ku] + Pi * wrapped(x - s.f);
      P = Pi * (P + s.GQG) * Pi.transpose();
      symmetrise(P);
    } else if (k + 1 < n) {
      const double dt = (e[ku + 1].t - e[ku].t).seconds();
      const Vec target = x;
      Vec y = target - (linearise(target, dt, p).f - target);
      const Step s = linearise(y, dt, p);
      const Mat Pi = s.Phi.inverse();
      y -= Pi * (s.f - target);
      x = y;
      P = Pi * (P + s.GQG) * Pi.transpose();
      symmetrise(P);
    }
    xb_pred[ku] = x, Pb_pred[ku] = P;
    update(x, P, e[ku], p, l0);
    r.backward.x.col(k) = x, r.backward.sigma.col(k) = sigma(P);
  }
  x = x0f;
  P = prior(p.initial_sigma);
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    if (k > 0) {
      const Vec& at = lin ? ref[ku - 1] : x;
      const Step s = linearise(at, (e[ku].t - e[ku - 1].t).seconds(), p);
      x = lin ? Vec(s.f + s.Phi * wrapped(x - at)) : s.f;
      P = s.Phi * P * s.Phi.transpose() + s.GQG;
      symmetrise(P);
    }
    update(x, P, e[ku], p, l0);
    r.forward.x.col(k) = x, r.forward.sigma.col(k) = sigma(P);
    // Two-filter combination with the backward prediction: x + P (P + Pb)^-1 (xb - x), P - P (P + Pb)^-1 P.
    const Eigen::LLT<Mat> llt(P + Pb_pred[ku]);
    Vec d = xb_pred[ku] - x;
    d(kAzimuth) = std::remainder(d(kAzimuth), 2.0 * M_PI);
    r.smoothed.x.col(k) = x + P * llt.solve(d);
    r.smoothed.sigma.col(k) = sigma(P - P * llt.solve(P));
  }
  return r;
}

}  // namespace dense

// Worst difference of a filter's output from the dense reference, in units of the reference's
// sigma of the same state and epoch (x), and relative to that sigma (sigma).
struct Worst {
  double x = 0, sigma = 0;
  void add(const Estimates& a, const Estimates& ref) {
    ASSERT_EQ(a.x.cols(), ref.x.cols());
    for (Eigen::Index k = 0; k < a.x.cols(); ++k)
      for (int s = 0; s < kStateCount; ++s) {
        const double sg = ref.sigma(s, k);
        x = std::max(x, std::fabs(a.x(s, k) - ref.x(s, k)) / sg);
        sigma = std::max(sigma, std::fabs(a.sigma(s, k) - ref.sigma(s, k)) / sg);
      }
  }
};

// Wheel curvature at every epoch as the pipeline feeds it (kObsCurvature), with a bias.
std::vector<EpochObservations> with_curvature(std::vector<EpochObservations> e, const std::vector<TruthEpoch>& truth) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t k = 0; k < e.size(); ++k) {
    e[k].mask |= kObsCurvature;
    e[k].kappa_per_m = truth[k].kappa + 3e-4 + 2e-4 * g(rng);
  }
  return e;
}

// The optimised forward filter, backward filter and two-filter smoother against the dense
// reference on the synthetic track (50 s at 20 Hz with 1 Hz GPS and the wheel curvature at every
// epoch), as an EKF and linearised about the first smoothed solution. The two evaluations round differently (FMA, order of sums, joint vs decorrelated GPS
// update, the dense inverse of Phi). Tolerances, x in units of sigma and sigma relative:
// forward 1e-9 (it starts from a tight prior: rounding stays near 1e-16 x the condition of P,
// measured 2e-10 / 6e-13 before the kernels were optimised); backward and smoothed 1e-6: the
// backward filter starts diffuse (1000 m on E, N, H, 10 m on l, against millimetres after the
// first fixes), and its first updates cancel ~10 of the 16 digits (measured 1.1e-7 / 1.3e-7
// backward, 4.8e-8 / 7.4e-8 smoothed with the session-2 kernels). Errors in the equations show far
// above that: leaving out only Gamma's 1/2 kappa dt^2 azimuth term gives 1e-5 (forward sigma) to
// 1e-3 (smoothed x).
TEST(AbsoluteModel, FiltersAndSmootherMatchDenseReference) {
  const SyntheticTrack track(200.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  const auto e = with_curvature(test::simulate(track, test::uniform_times(50.0, 0.05), 20, nz, truth), truth);
  AbsoluteModelParams p = test::params_for(nz);
  p.gating.enabled = false;
  const StateVector x0f = initial_state_from_data(e, p, false), x0b = initial_state_from_data(e, p, true);
  SmootherOptions opt;
  opt.initial_forward = std::span<const StateVector>(&x0f, 1);
  opt.initial_backward = std::span<const StateVector>(&x0b, 1);
  const SmootherResult r = smooth(e, p, opt);
  ASSERT_TRUE(r.ok) << r.error;
  const dense::Result ref = dense::smooth(e, p, x0f, x0b, e.front().odometer_m);
  Worst f, b, s;
  f.add(r.forward, ref.forward);
  b.add(r.backward, ref.backward);
  s.add(r.smoothed, ref.smoothed);
  std::printf("worst vs dense: forward x %.2e sigma %.2e, backward x %.2e sigma %.2e, smoothed x %.2e sigma %.2e\n",
              f.x, f.sigma, b.x, b.sigma, s.x, s.sigma);
  EXPECT_LT(f.x, 1e-9);
  EXPECT_LT(f.sigma, 1e-9);
  for (const Worst* w : {&b, &s}) {
    EXPECT_LT(w->x, 1e-6);
    EXPECT_LT(w->sigma, 1e-6);
  }
  // The forward filter alone (forward_filter) runs the same kernels.
  const SmootherResult fo = forward_filter(e, p, opt);
  ASSERT_TRUE(fo.ok);
  Worst f2;
  f2.add(fo.forward, ref.forward);
  EXPECT_LT(f2.x, 1e-9);
  EXPECT_LT(f2.sigma, 1e-9);
  // A pass linearised about the first smoothed solution (the pipeline's later iterations): the
  // backward filter starts from the diffuse prior (1000 x the initial sigma), same tolerances.
  std::vector<StateVector> about(e.size());
  for (std::size_t k = 0; k < e.size(); ++k) about[k] = r.smoothed.x.col(static_cast<Eigen::Index>(k));
  SmootherOptions lin = opt;
  lin.reference = about;
  const SmootherResult rl = smooth(e, p, lin);
  ASSERT_TRUE(rl.ok) << rl.error;
  const dense::Result refl = dense::smooth(e, p, x0f, x0b, e.front().odometer_m, about);
  Worst fl, bl, sl;
  fl.add(rl.forward, refl.forward);
  bl.add(rl.backward, refl.backward);
  sl.add(rl.smoothed, refl.smoothed);
  std::printf("linearised: forward x %.2e sigma %.2e, backward x %.2e sigma %.2e, smoothed x %.2e sigma %.2e\n", fl.x,
              fl.sigma, bl.x, bl.sigma, sl.x, sl.sigma);
  EXPECT_LT(fl.x, 1e-9);
  EXPECT_LT(fl.sigma, 1e-9);
  for (const Worst* w : {&bl, &sl}) {
    EXPECT_LT(w->x, 1e-6);
    EXPECT_LT(w->sigma, 1e-6);
  }
}

// SmootherOptions::smoothed_sigma = false: no smoothed sigma (0 columns), the same smoothed x bit
// for bit, the same counts; for both smoothers and with a reference.
TEST(AbsoluteModel, SmoothedSigmaOptionLeavesTheStatesUnchanged) {
  const SyntheticTrack track(200.0);
  const SimNoise nz;
  std::vector<TruthEpoch> truth;
  const auto e = with_curvature(test::simulate(track, test::uniform_times(60.0, 0.05), 20, nz, truth), truth);
  const AbsoluteModelParams p = test::params_for(nz);
  const SmootherResult first = smooth(e, p);
  ASSERT_TRUE(first.ok) << first.error;
  std::vector<StateVector> ref(e.size());
  for (std::size_t k = 0; k < e.size(); ++k) ref[k] = first.smoothed.x.col(static_cast<Eigen::Index>(k));
  for (const test::SmootherKind kind : {test::SmootherKind::TwoFilter, test::SmootherKind::Rts})
    for (const bool with_ref : {false, true}) {
      SmootherOptions with;
      if (with_ref) with.reference = ref;
      SmootherOptions without = with;
      without.smoothed_sigma = false;
      const SmootherResult a = test::smooth_by(kind, e, p, with), b = test::smooth_by(kind, e, p, without);
      ASSERT_TRUE(a.ok && b.ok);
      EXPECT_EQ(a.smoothed.sigma.cols(), static_cast<Eigen::Index>(e.size()));
      EXPECT_GT(a.smoothed.sigma.minCoeff(), 0.0);
      EXPECT_EQ(b.smoothed.sigma.cols(), 0);
      ASSERT_EQ(b.smoothed.x.cols(), a.smoothed.x.cols());
      EXPECT_TRUE((a.smoothed.x.array() == b.smoothed.x.array()).all()) << "kind " << static_cast<int>(kind) << " reference " << with_ref;
      EXPECT_TRUE((a.forward.x.array() == b.forward.x.array()).all());
      EXPECT_EQ(a.forward_stats.total_rejected(), b.forward_stats.total_rejected());
      EXPECT_EQ(a.backward_stats.total_rejected(), b.backward_stats.total_rejected());
    }
}

}  // namespace
}  // namespace trolley::estimation
