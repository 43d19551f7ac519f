// Which case of the synchronisation (5.3.4) applies, and the PPS case's convolution with the
// identity filter (m = 1, p = 2) the pipeline uses on channels that are pre-filtered already.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "processing/filters/sync.hpp"

namespace trolley::filters {
namespace {

Eigen::VectorXd grid(int n, double dt, double t0 = 0.0) {
  Eigen::VectorXd t(n);
  for (int i = 0; i < n; ++i) t(i) = t0 + i * dt;
  return t;
}

TEST(SyncGrid, PpsTriggeredSamplesAreOnTheEpochGrid) {
  const Eigen::VectorXd t = grid(50 * 60 + 1, 0.02);  // 50 Hz for a minute
  const Eigen::VectorXd epochs = grid(61, 1.0);       // GPS seconds
  EXPECT_TRUE(samples_on_epoch_grid(t, epochs, 1e-3));
}

TEST(SyncGrid, PolledJitteredShiftedOrGappedSamplesAreNot) {
  const Eigen::VectorXd epochs = grid(61, 1.0);
  Eigen::VectorXd jitter = grid(3001, 0.02);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 0.002);  // a polled Modbus ADC: ms of host jitter
  for (Eigen::Index i = 1; i + 1 < jitter.size(); ++i) jitter(i) += g(rng);
  EXPECT_FALSE(samples_on_epoch_grid(jitter, epochs, 1e-3));
  EXPECT_FALSE(samples_on_epoch_grid(grid(3001, 0.02, 0.005), epochs, 1e-3));  // 5 ms off the seconds
  Eigen::VectorXd gap(3000);
  for (int i = 0, j = 0; i < 3001; ++i)
    if (i != 1500) gap(j++) = i * 0.02;  // one sample lost
  EXPECT_FALSE(samples_on_epoch_grid(gap, epochs, 1e-3));
  EXPECT_FALSE(samples_on_epoch_grid(Eigen::VectorXd::Zero(1), epochs, 1e-3));
}

TEST(SyncGrid, IdentityConvolutionTakesTheCoincidingSample) {
  const Eigen::VectorXd t = grid(501, 0.02);
  Eigen::VectorXd y(501);
  for (int i = 0; i < 501; ++i) y(i) = std::sin(0.37 * i) + 0.01 * i;
  Eigen::VectorXd epochs(4);
  epochs << 0.0, 1.0, 5.0, 10.0;
  SyncConvolveParams p;
  p.filter = {1, 2, Derivative::Value};  // the quadratic through three samples: the sample itself
  const Eigen::VectorXd z = sync_convolve(t, y, epochs, p);
  for (int e = 0; e < 4; ++e) EXPECT_NEAR(z(e), y(static_cast<Eigen::Index>(std::lround(epochs(e) / 0.02))), 1e-12);
}

}  // namespace
}  // namespace trolley::filters
