// Tests of trolley::numeric (the helpers process_run, the estimation, models and calibration
// share) and filters::local_poly_filter_strided.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "processing/filters/polyfir.hpp"
#include "processing/numeric/numeric.hpp"

namespace trolley::numeric {
namespace {

TEST(Numeric, PiIsTheLiteralsDouble) { EXPECT_EQ(kPi, 3.14159265358979323846); }

TEST(Numeric, WrapRemainderIsHalfOpenBelowAndExact) {
  EXPECT_EQ(wrap_pi_remainder(kPi), kPi);    // (-pi, pi]: pi stays
  EXPECT_EQ(wrap_pi_remainder(-kPi), kPi);   // -pi goes to pi
  EXPECT_EQ(wrap_pi_remainder(0.1), 0.1);    // no rounding through a + pi
  EXPECT_NEAR(wrap_pi_remainder(1.5 * kPi), -0.5 * kPi, 1e-15);
  EXPECT_NEAR(wrap_pi_remainder(-2.5 * kPi), -0.5 * kPi, 1e-15);
  const double big = wrap_pi_remainder(1e6);  // a diverged azimuth: one remainder, in range
  EXPECT_GT(big, -kPi);
  EXPECT_LE(big, kPi);
  EXPECT_NEAR(std::sin(big), std::sin(1e6), 1e-9);
  EXPECT_TRUE(std::isnan(wrap_pi_remainder(std::nan(""))));
  EXPECT_TRUE(std::isinf(wrap_pi_remainder(INFINITY)));  // non-finite passes through
}

TEST(Numeric, WrapFmodIsHalfOpenAboveAndRoundsAtAPlusPi) {
  EXPECT_EQ(wrap_pi_fmod(kPi), -kPi);   // [-pi, pi): pi goes to -pi
  EXPECT_EQ(wrap_pi_fmod(-kPi), -kPi);
  EXPECT_NEAR(wrap_pi_fmod(1.5 * kPi), -0.5 * kPi, 1e-15);
  EXPECT_NEAR(wrap_pi_fmod(-2.5 * kPi), -0.5 * kPi, 1e-15);
  // The two conventions differ in the last bits away from the branch cut: 0.1 + pi rounds.
  EXPECT_NEAR(wrap_pi_fmod(0.1), 0.1, 4e-16);
  EXPECT_NE(wrap_pi_fmod(0.1), wrap_pi_remainder(0.1));
  EXPECT_TRUE(std::isnan(wrap_pi_fmod(std::nan(""))));
  EXPECT_TRUE(std::isnan(wrap_pi_fmod(INFINITY)));
}

TEST(Numeric, MedianStep) {
  Eigen::VectorXd u(5);
  u << 0.0, 1.0, 3.0, 4.0, 5.0;  // steps 1, 2, 1, 1
  EXPECT_EQ(median_step(u), 1.0);
  Eigen::VectorXd v(3);
  v << 0.0, 1.0, 3.0;  // steps 1, 2: the upper median
  EXPECT_EQ(median_step(v), 2.0);
  EXPECT_TRUE(std::isnan(median_step(Eigen::VectorXd::Zero(1))));
}

TEST(Numeric, RunningMedianIgnoresAShortOutlierStretch) {
  const int n = 41;
  Eigen::VectorXd u(n), x(n);
  for (int i = 0; i < n; ++i) u[i] = 0.5 * i, x[i] = 2.0 + 0.01 * i;  // 2 samples per 1-unit bin
  for (int i = 18; i < 22; ++i) x[i] = 100.0;                          // 2 bins of outliers
  const Eigen::VectorXd y = running_median(u, x, 5.0);
  ASSERT_EQ(y.size(), n);
  for (int i = 0; i < n; ++i) {
    EXPECT_TRUE(std::isfinite(y[i])) << i;
    // The trend rises 0.02 per unit: the median over +-5 units (one-sided at the ends) may lag it
    // by up to 0.1; the outliers (98 off) must not show at all.
    EXPECT_LT(std::abs(y[i] - (2.0 + 0.01 * i)), 0.1) << i;
  }
}

TEST(Numeric, RunningMedianNaNWithoutDataAndForADivergedAbscissa) {
  Eigen::VectorXd u(3), x(3);
  u << 0.0, 1.0, 2.0;
  x << NAN, NAN, NAN;
  EXPECT_TRUE(running_median(u, x, 2.0).array().isNaN().all());
  u << 0.0, 1.0, 1e9;
  x << 1.0, 1.0, 1.0;
  EXPECT_TRUE(running_median(u, x, 2.0).array().isNaN().all());
}

TEST(Numeric, InterpLinearInsideNaNOutside) {
  const std::vector<double> u{0.0, 1.0, 3.0}, y{0.0, 10.0, 30.0};
  EXPECT_EQ(interp(u, y, 0.0), 0.0);
  EXPECT_EQ(interp(u, y, 2.0), 20.0);
  EXPECT_EQ(interp(u, y, 3.0), 30.0);
  EXPECT_TRUE(std::isnan(interp(u, y, -0.1)));
  EXPECT_TRUE(std::isnan(interp(u, y, 3.1)));
  EXPECT_TRUE(std::isnan(interp({}, {}, 0.0)));
}

TEST(Numeric, StridedLocalPolyMatchesTheFullFilterOnALine) {
  // A line is reproduced exactly by a local line, so the strided filter (fit every 5th sample,
  // interpolated between) equals the full one up to rounding up to the last fitted sample
  // (index 195); the samples after it hold its value.
  const int n = 200;
  Eigen::VectorXd u(n), x(n);
  for (int i = 0; i < n; ++i) u[i] = 0.1 * i, x[i] = 3.0 + 0.5 * u[i];
  const auto full = filters::local_poly_filter(u, x, 2.0, 1, filters::Derivative::Value);
  const auto strided = filters::local_poly_filter_strided(u, x, 2.0, 1, filters::Derivative::Value, 5);
  ASSERT_EQ(strided.size(), n);
  for (int i = 0; i <= 195; ++i) EXPECT_NEAR(strided[i], full[i], 1e-12) << i;
  for (int i = 196; i < n; ++i) EXPECT_EQ(strided[i], strided[195]) << i;
  const auto slope = filters::local_poly_filter_strided(u, x, 2.0, 1, filters::Derivative::First, 5);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(slope[i], 0.5, 1e-12) << i;
  // stride 1: exactly the full filter
  EXPECT_EQ(filters::local_poly_filter_strided(u, x, 2.0, 1, filters::Derivative::Value, 1), full);
}

}  // namespace
}  // namespace trolley::numeric
