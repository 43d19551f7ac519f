// white_noise_sigma and combined_noise_gain (processing/filters/noise.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "processing/filters/noise.hpp"

using namespace trolley::filters;

namespace {
// 50 Hz samples of a cant-like signal walked at 2 m/s: a 3 m wave of 1.3 mrad and a ramp, plus
// white noise of sigma.
Eigen::VectorXd noisy_track(double sigma, uint32_t seed, int n = 20000) {
  std::mt19937 g(seed);
  std::normal_distribution<double> w(0.0, sigma);
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) {
    const double l = 2.0 * i / 50.0;
    x[i] = 1.3e-3 * std::sin(2 * std::numbers::pi * l / 3.0) + 1e-5 * l + w(g);
  }
  return x;
}
}  // namespace

TEST(WhiteNoiseSigma, RecoversTheNoiseUnderASmoothSignal) {
  const PolyFirSpec val{2, 3, Derivative::Value};
  for (double sigma : {5e-6, 20e-6, 100e-6}) {
    // 20000 samples: the MAD's relative standard error is about 1.1 / sqrt(n) = 0.8 %; the 3 m
    // wave at 25 samples per metre leaves a residual of 2e-8 rad through the 5-point cubic.
    EXPECT_NEAR(white_noise_sigma(noisy_track(sigma, 7), {}, val) / sigma, 1.0, 0.04) << sigma;
  }
}

TEST(WhiteNoiseSigma, IgnoresSpikesAndLabelledSamples) {
  const PolyFirSpec val{2, 3, Derivative::Value};
  Eigen::VectorXd x = noisy_track(20e-6, 9);
  std::vector<uint8_t> ok(static_cast<size_t>(x.size()), 1);
  for (Eigen::Index i = 100; i < x.size(); i += 500) x[i] += 5e-3;  // weld spikes, unlabelled
  for (Eigen::Index i = 300; i < x.size(); i += 700) x[i] = NAN, ok[static_cast<size_t>(i) + 1] = 0;
  EXPECT_NEAR(white_noise_sigma(x, ok, val) / 20e-6, 1.0, 0.05);
}

TEST(WhiteNoiseSigma, NanWithTooFewSamples) {
  const PolyFirSpec val{2, 3, Derivative::Value};
  EXPECT_TRUE(std::isnan(white_noise_sigma(Eigen::VectorXd::Zero(10), {}, val)));
  Eigen::VectorXd x = noisy_track(20e-6, 1, 200);
  std::vector<uint8_t> none(200, 0);
  EXPECT_TRUE(std::isnan(white_noise_sigma(x, none, val)));
}

TEST(CombinedNoiseGain, ClosedFormAndMonteCarlo) {
  Eigen::VectorXd a(1), b(3);
  a << 1.0;
  b << -0.5, 0.0, 0.5;
  EXPECT_DOUBLE_EQ(combined_noise_gain(a, b, 2.0), 3.0);  // (-1)^2 + 1^2 + 1^2
  // (4.36) as the pipeline uses it: 5-point cubic value + T_R / dt x the 21-point cubic slope.
  const Eigen::VectorXd val = poly_fir_coefficients({2, 3, Derivative::Value});
  const Eigen::VectorXd d1 = poly_fir_coefficients({10, 3, Derivative::First});
  const double c = 0.3 / 0.02, gain = combined_noise_gain(val, d1, c);
  std::mt19937 g(5);
  std::normal_distribution<double> w(0.0, 1.0);
  const int n = 200000;
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) x[i] = w(g);
  const Eigen::VectorXd y = poly_fir_apply(x, 1.0, {2, 3, Derivative::Value}) + c * poly_fir_apply(x, 1.0, {10, 3, Derivative::First});
  double s2 = 0;
  for (int i = 20; i < n - 20; ++i) s2 += y[i] * y[i];
  // 2e5 correlated samples (about 20 per independent one): the variance is good to about 1 %.
  EXPECT_NEAR(s2 / (n - 40) / gain, 1.0, 0.03);
}
