// Tests of trolley::filters against the thesis's closed forms (5.9)-(5.16) and exact polynomials.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "processing/filters/mad.hpp"
#include "processing/filters/polyfir.hpp"
#include "processing/filters/reconstruct.hpp"
#include "processing/filters/sync.hpp"

namespace trolley::filters {
namespace {

// Coefficients in double from exact rationals; 1e-14 allows for the QR's rounding.
constexpr double kTight = 1e-14;

TEST(Reconstruct, RatiometricAndLinearCurve) {
  EXPECT_DOUBLE_EQ(ratiometric(2.4, 0.0, 4.8), 0.5);  // nominal levels of 4.3
  // Ratiometric: a common drift of supply and sensor cancels.
  EXPECT_DOUBLE_EQ(ratiometric(2.5 * 1.01 + 0.1, 0.1, 5.0 * 1.01 + 0.1), 0.5);
  EXPECT_TRUE(std::isnan(ratiometric(1.0, 2.0, 2.0)));  // no span
  EXPECT_TRUE(std::isnan(ratiometric(1.0, 3.0, 2.0)));  // inverted span
  Eigen::VectorXd u(3), g(3), r(3);
  u << 0.0, 2.4, 4.8;
  g << 0.0, 0.0, 0.0;
  r << 4.8, 4.8, 4.8;
  const LinearCharacteristic c{0.5235987755982988, -0.2617993877991494};  // +-15 deg (calibration.toml)
  const Eigen::VectorXd y = reconstruct(u, g, r, c);
  EXPECT_NEAR(y(0), -0.2617993877991494, 1e-15);
  EXPECT_NEAR(y(1), 0.0, 1e-15);
  EXPECT_NEAR(y(2), 0.2617993877991494, 1e-15);
}

TEST(PolyFir, ReproducesThesisFiveTapCubicCoefficients) {
  const Eigen::VectorXd b0 = poly_fir_coefficients({2, 3, Derivative::Value});
  const double e0[5] = {-3, 12, 17, 12, -3};  // (5.9), / 35
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(b0(i), e0[i] / 35.0, kTight) << i;
  const Eigen::VectorXd b1 = poly_fir_coefficients({2, 3, Derivative::First});
  const double e1[5] = {1, -8, 0, 8, -1};  // (5.13), / 12
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(b1(i), e1[i] / 12.0, kTight) << i;
  const Eigen::VectorXd b2 = poly_fir_coefficients({2, 3, Derivative::Second});
  const double e2[5] = {2, -1, -2, -1, 2};  // (5.14) b_2, / 14; the acceleration is 2 b_2 (5.12)
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(b2(i), 2.0 * e2[i] / 14.0, kTight) << i;
}

TEST(PolyFir, NoiseGainsMatchThesis) {
  // Exact: 595/1225 = 0.4857 (5.10: 0.49), 130/144 = 0.9028 (5.15: 0.90), 4*14/196 = 0.2857 (5.16: 0.29).
  EXPECT_NEAR(poly_fir_noise_gain(poly_fir_coefficients({2, 3, Derivative::Value})), 595.0 / 1225.0, kTight);
  EXPECT_NEAR(poly_fir_noise_gain(poly_fir_coefficients({2, 3, Derivative::First})), 130.0 / 144.0, kTight);
  EXPECT_NEAR(poly_fir_noise_gain(poly_fir_coefficients({2, 3, Derivative::Second})), 56.0 / 196.0, kTight);
  // And as the thesis rounds them.
  EXPECT_NEAR(poly_fir_noise_gain(poly_fir_coefficients({2, 3, Derivative::Value})), 0.49, 0.005);
  EXPECT_NEAR(poly_fir_noise_gain(poly_fir_coefficients({2, 3, Derivative::First})), 0.90, 0.005);
  EXPECT_NEAR(poly_fir_noise_gain(poly_fir_coefficients({2, 3, Derivative::Second})), 0.29, 0.005);
}

TEST(PolyFir, GeneralWindowMatchesIndependentSavitzkyGolay) {
  // Savitzky-Golay (1964) tables: 7-point quadratic smoothing (-2, 3, 6, 7, 6, 3, -2)/21 and
  // 7-point quadratic first derivative (-3, -2, -1, 0, 1, 2, 3)/28.
  const Eigen::VectorXd s = poly_fir_coefficients({3, 2, Derivative::Value});
  const double es[7] = {-2, 3, 6, 7, 6, 3, -2};
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(s(i), es[i] / 21.0, kTight);
  const Eigen::VectorXd d = poly_fir_coefficients({3, 2, Derivative::First});
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(d(i), (i - 3) / 28.0, kTight);
  EXPECT_TRUE(poly_fir_coefficients({2, 5, Derivative::Value}).size() == 0);  // order >= window
}

TEST(PolyFir, ExactOnCubicIncludingShiftedEdgesAndDerivatives) {
  const double dt = 0.05;
  const int n = 40;
  Eigen::VectorXd x(n);
  auto f = [](double t) { return 1.0 - 2.0 * t + 0.7 * t * t - 0.3 * t * t * t; };
  auto f1 = [](double t) { return -2.0 + 1.4 * t - 0.9 * t * t; };
  auto f2 = [](double t) { return 1.4 - 1.8 * t; };
  for (int i = 0; i < n; ++i) x(i) = f(i * dt);
  const PolyFirSpec s0{3, 3, Derivative::Value}, s1{3, 3, Derivative::First}, s2{3, 3, Derivative::Second};
  const Eigen::VectorXd y0 = poly_fir_apply(x, dt, s0), y1 = poly_fir_apply(x, dt, s1), y2 = poly_fir_apply(x, dt, s2);
  for (int i = 0; i < n; ++i) {  // every sample, edges included (Shift keeps exactness to order p)
    EXPECT_NEAR(y0(i), f(i * dt), 1e-12) << i;
    EXPECT_NEAR(y1(i), f1(i * dt), 1e-10) << i;
    EXPECT_NEAR(y2(i), f2(i * dt), 1e-8) << i;
  }
  const Eigen::VectorXd yd = poly_fir_apply(x, dt, s0, EdgeMode::Discard);
  EXPECT_TRUE(std::isnan(yd(0)) && std::isnan(yd(2)) && std::isnan(yd(n - 1)) && std::isnan(yd(n - 3)));
  EXPECT_NEAR(yd(3), f(3 * dt), 1e-12);
  // Labelled samples are left out and the fit stays exact.
  std::vector<uint8_t> valid(n, 1);
  valid[10] = valid[11] = 0;
  Eigen::VectorXd xb = x;
  xb(10) = 100.0, xb(11) = -50.0;
  const Eigen::VectorXd yb = poly_fir_apply(xb, dt, s0, EdgeMode::Shift, valid);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(yb(i), f(i * dt), 1e-11) << i;
}

TEST(PolyFir, MeasuredNoiseGainMatchesCoefficientGain) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = 200000;
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) x(i) = g(rng);
  const Eigen::VectorXd y = poly_fir_apply(x, 1.0, {2, 3, Derivative::Value}, EdgeMode::Discard);
  double s = 0;
  int c = 0;
  for (int i = 0; i < n; ++i)
    if (std::isfinite(y(i))) s += y(i) * y(i), ++c;
  // Sample variance of 2e5 correlated values: relative sd about sqrt(2 * 5 / 2e5) = 0.7 %; 3 %.
  EXPECT_NEAR(s / c, 595.0 / 1225.0, 0.03 * 595.0 / 1225.0);
}

TEST(LocalPoly, NonEquidistantExactAndScaled) {
  // Chainage-like abscissae far from zero, irregular spacing: a cubic is reproduced exactly.
  std::vector<double> u, x;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> step(0.1, 0.4);
  double a = 12000.0;
  for (int i = 0; i < 200; ++i) {
    u.push_back(a);
    const double s = a - 12000.0;
    x.push_back(3.0 + 0.1 * s - 0.002 * s * s + 1e-5 * s * s * s);
    a += step(rng);
  }
  Eigen::VectorXd U = Eigen::Map<Eigen::VectorXd>(u.data(), 200), X = Eigen::Map<Eigen::VectorXd>(x.data(), 200);
  const Eigen::VectorXd y = local_poly_filter(U, X, 1.5, 3, Derivative::Value);
  const Eigen::VectorXd d = local_poly_filter(U, X, 1.5, 3, Derivative::First);
  for (int i = 0; i < 200; ++i) {
    const double s = u[i] - 12000.0;
    EXPECT_NEAR(y(i), x[i], 1e-8);
    EXPECT_NEAR(d(i), 0.1 - 0.004 * s + 3e-5 * s * s, 1e-7);
  }
}

TEST(Sync, ConvolutionAtCoincidingEpochs) {
  // PPS-disciplined 20 Hz ADC, 1 Hz GPS epochs on sample instants; quadratic signal: exact.
  const int n = 400;
  Eigen::VectorXd t(n), y(n);
  for (int i = 0; i < n; ++i) t(i) = 0.05 * i, y(i) = 2.0 + 0.3 * t(i) - 0.01 * t(i) * t(i);
  Eigen::VectorXd te(5);
  te << 1.0, 5.0, 10.0, 19.95, 30.0;  // the last has no sample
  const Eigen::VectorXd z = sync_convolve(t, y, te, {});
  for (int e = 0; e < 4; ++e) EXPECT_NEAR(z(e), 2.0 + 0.3 * te(e) - 0.01 * te(e) * te(e), 1e-12);
  EXPECT_TRUE(std::isnan(z(4)));
}

TEST(Sync, CubicLocalPolynomialBetweenSamples) {
  // Unsynchronised 10 Hz samples with jitter; epochs in between: a cubic is interpolated exactly,
  // gaps and the outside give NaN.
  std::vector<double> tv, yv;
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> jit(-0.02, 0.02);
  auto f = [](double t) { return 0.5 - 0.2 * t + 0.03 * t * t - 0.001 * t * t * t; };
  for (int i = 0; i < 300; ++i) {
    const double t = 0.1 * i + jit(rng);
    if (t > 12.0 && t < 15.0) continue;  // a 3 s gap
    tv.push_back(t);
    yv.push_back(f(t));
  }
  const Eigen::VectorXd T = Eigen::Map<Eigen::VectorXd>(tv.data(), static_cast<Eigen::Index>(tv.size()));
  const Eigen::VectorXd Y = Eigen::Map<Eigen::VectorXd>(yv.data(), static_cast<Eigen::Index>(yv.size()));
  Eigen::VectorXd te(4);
  te << 1.234, 7.5, 13.5, 40.0;
  const Eigen::VectorXd z = sync_local_poly(T, Y, te, {});
  EXPECT_NEAR(z(0), f(1.234), 1e-11);
  EXPECT_NEAR(z(1), f(7.5), 1e-11);
  EXPECT_TRUE(std::isnan(z(2)));  // 1.5 s from the nearest sample > max_gap 1 s
  EXPECT_TRUE(std::isnan(z(3)));  // outside
  SyncPolyParams pd;
  pd.derivative = Derivative::First;
  const Eigen::VectorXd r = sync_local_poly(T, Y, te, pd);
  EXPECT_NEAR(r(1), -0.2 + 0.06 * 7.5 - 0.003 * 7.5 * 7.5, 1e-9);
}

TEST(Mad, LabelsSpikesKeepsStepsAndRamps) {
  // Figure 5-5 situation: a slowly varying signal with spikes; window 21, k 4.
  const int n = 300;
  Eigen::VectorXd x(n);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 0.01);
  for (int i = 0; i < n; ++i) x(i) = 0.001 * i + (i >= 150 ? 1.0 : 0.0) + g(rng);  // ramp + step
  const int spikes[4] = {0, 40, 151, 299};  // including both edges and right after the step
  for (int s : spikes) x(s) += 0.5;
  x(100) = NAN;
  const MadResult r = mad_label(x);
  for (int s : spikes) EXPECT_EQ(r.label[static_cast<std::size_t>(s)], SampleLabel::Blunder) << s;
  EXPECT_EQ(r.label[100], SampleLabel::Missing);
  EXPECT_EQ(r.missing, 1u);
  // Gaussian noise at 4 MAD (= 2.7 sigma) labels ~0.7 % of good samples; the step itself must not
  // be labelled: allow 6 false labels in 300.
  EXPECT_GE(r.blunders, 4u);
  EXPECT_LE(r.blunders, 10u);
  EXPECT_EQ(r.label[149], SampleLabel::Good);
  EXPECT_EQ(r.label[150], SampleLabel::Good);
  // (5.3) substitutes the window median, keeps the others.
  EXPECT_NEAR(r.substituted(40), r.median(40), 0.0);
  EXPECT_EQ(r.substituted(41), x(41));
  EXPECT_EQ(r.substituted.size(), n);
}

TEST(Mad, HandComputedWindow) {
  // 5-sample window over {1, 2, 3, 4, 100}: median 3, |dev| = {2, 1, 0, 1, 97}, mad 1; k = 4.
  Eigen::VectorXd x(5);
  x << 1, 2, 3, 4, 100;
  const MadResult r = mad_label(x, {5, 4.0, 0.0});
  EXPECT_EQ(r.median(4), 3.0);
  EXPECT_EQ(r.mad(4), 1.0);
  EXPECT_EQ(r.label[4], SampleLabel::Blunder);  // d = 97 > 4
  EXPECT_EQ(r.label[0], SampleLabel::Good);     // d = 2 <= 4
  EXPECT_EQ(r.blunders, 1u);
  // A flat quantised channel: mad = 0 labels a one-LSB step unless a floor is given.
  Eigen::VectorXd q = Eigen::VectorXd::Constant(30, 1.0);
  q(15) = 1.001;
  EXPECT_EQ(mad_label(q).blunders, 1u);
  EXPECT_EQ(mad_label(q, {21, 4.0, 0.001}).blunders, 0u);
}


TEST(Mad, MatchesBruteForceWindowsWithGapsTiesAndShortSeries) {
  // Reference: each sample's window copied, sorted, medians read off (5.2)-(5.4) directly.
  // NaNs make even counts (mean of the two middle values), quantised values make ties.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (int window : {3, 5, 21}) {
    for (int n : {2, 4, 15, 400}) {
      Eigen::VectorXd x(n);
      for (int i = 0; i < n; ++i) {
        x(i) = std::round(4.0 * g(rng)) / 4.0;                 // ties
        if (u01(rng) < 0.05) x(i) += 20.0;                     // blunders
        if (u01(rng) < 0.1) x(i) = NAN;                        // gaps
      }
      const MadResult r = mad_label(x, {window, 3.0, 0.0});
      const std::size_t w = static_cast<std::size_t>(window), nn = static_cast<std::size_t>(n);
      auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        const std::size_t c = v.size();
        return c % 2 ? v[c / 2] : 0.5 * (v[c / 2 - 1] + v[c / 2]);
      };
      std::size_t blunders = 0;
      for (std::size_t i = 0; i < nn; ++i) {
        const auto ii = static_cast<Eigen::Index>(i);
        if (!std::isfinite(x(ii))) {
          EXPECT_EQ(r.label[i], SampleLabel::Missing);
          continue;
        }
        std::size_t s0 = i >= w / 2 ? i - w / 2 : 0;
        if (nn >= w && s0 + w > nn) s0 = nn - w;
        std::vector<double> v;
        for (std::size_t j = s0; j < std::min(nn, s0 + w); ++j)
          if (std::isfinite(x(static_cast<Eigen::Index>(j)))) v.push_back(x(static_cast<Eigen::Index>(j)));
        if (v.size() < 3) {
          EXPECT_EQ(r.label[i], SampleLabel::Good);
          EXPECT_TRUE(std::isnan(r.median(ii)));
          continue;
        }
        const double med = median(v);
        std::vector<double> dev;
        for (double y : v) dev.push_back(std::fabs(y - med));
        const double mad = median(dev);
        EXPECT_EQ(r.median(ii), med) << window << " " << n << " " << i;
        EXPECT_EQ(r.mad(ii), mad) << window << " " << n << " " << i;
        const bool blunder = std::fabs(x(ii) - med) > 3.0 * mad;
        EXPECT_EQ(r.label[i], blunder ? SampleLabel::Blunder : SampleLabel::Good) << i;
        blunders += blunder;
      }
      EXPECT_EQ(r.blunders, blunders);
    }
  }
}

}  // namespace
}  // namespace trolley::filters
