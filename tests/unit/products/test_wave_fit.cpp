// fit_wave / chainage_lag_m: a wave of known amplitude and phase on a trend, with noise.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "processing/products/wave_fit.hpp"

using namespace trolley::products;

namespace {
std::vector<double> wave(const std::vector<double>& l, double amp, double lam, double phase, double shift_m) {
  std::vector<double> y;
  for (double x : l) y.push_back(amp * std::sin(2 * std::numbers::pi * (x - shift_m) / lam + phase));
  return y;
}
}  // namespace

TEST(WaveFit, RecoversAmplitudeAndPhaseOnATrendWithNoise) {
  std::mt19937 g(3);
  std::normal_distribution<double> n(0.0, 0.1);
  std::vector<double> l;
  for (double x = 1000.0; x < 1060.0; x += 0.25) l.push_back(x);
  auto y = wave(l, 2.0, 5.0, 0.7, 0.0);
  for (size_t i = 0; i < l.size(); ++i) y[i] += 3.0 + 0.02 * (l[i] - 1000.0) + n(g);
  const WaveFit f = fit_wave(l, y, 5.0);
  ASSERT_EQ(f.samples, l.size());
  // 240 samples with 0.1 noise: the amplitude's standard error is 0.1 sqrt(2 / 240) = 0.009.
  EXPECT_NEAR(f.amplitude, 2.0, 0.04);
  EXPECT_NEAR(f.phase_rad, 0.7, 0.02);
  EXPECT_NEAR(f.rms_residual, 0.1, 0.02);
}

TEST(WaveFit, LagIsPositiveWhenTheProcessedWaveLiesAtLargerChainage) {
  std::vector<double> l;
  for (double x = 0; x < 40; x += 0.1) l.push_back(x);
  const WaveFit t = fit_wave(l, wave(l, 1.0, 9.0, 0.2, 0.0), 9.0);
  const WaveFit p = fit_wave(l, wave(l, 1.0, 9.0, 0.2, 0.015), 9.0);  // 15 mm later
  EXPECT_NEAR(chainage_lag_m(p, t, 9.0), 0.015, 1e-9);
  EXPECT_NEAR(chainage_lag_m(t, p, 9.0), -0.015, 1e-9);
}

TEST(WaveFit, RefusesTooFewOrNonFiniteSamples) {
  const std::vector<double> l = {0, 1, 2, 3, 4}, y = {0, 1, 0, -1, 0};
  EXPECT_EQ(fit_wave(l, y, 4.0).samples, 0u);
  std::vector<double> l2, y2;
  for (int i = 0; i < 50; ++i) l2.push_back(0.1 * i), y2.push_back(i % 10 == 0 ? 1.0 : NAN);
  EXPECT_EQ(fit_wave(l2, y2, 2.0).samples, 0u);  // 5 finite pairs of 50
  EXPECT_EQ(fit_wave(l2, std::vector<double>(50, 1.0), 0.0).samples, 0u);  // no wavelength
}
