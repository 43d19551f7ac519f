// Wrong-fix detection on GPS residual series with a known offset stretch.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "processing/estimation/wrong_fix.hpp"

namespace trolley::estimation {
namespace {

// 1 Hz residuals: white noise at the reported sigma (8 mm / 20 mm) plus a first-order Gauss-Markov
// part (3 mm / 8 mm, 60 s) like the simulator's receiver, optionally an offset for a stretch.
std::vector<GpsResidual> series(int n, unsigned seed, int jump_from = -1, int jump_len = 0, double oE = 0, double oN = 0,
                                double oH = 0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  const double a = std::exp(-1.0 / 60.0), b = std::sqrt(1 - a * a);
  double gm[3] = {0, 0, 0};
  std::vector<GpsResidual> r(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    for (int c = 0; c < 3; ++c) gm[c] = a * gm[c] + b * (c < 2 ? 0.003 : 0.008) * g(rng);
    auto& e = r[static_cast<size_t>(k)];
    e.t_s = k;
    e.valid = true;
    e.sigma_h_m = 0.008, e.sigma_v_m = 0.020;
    // The simulator's white part is 6 / 15 mm; together with the GM part the reported 8 / 20 mm.
    e.dE_m = 0.006 * g(rng) + gm[0];
    e.dN_m = 0.006 * g(rng) + gm[1];
    e.dH_m = 0.015 * g(rng) + gm[2];
    if (k >= jump_from && k < jump_from + jump_len) e.dE_m += oE, e.dN_m += oN, e.dH_m += oH;
  }
  return r;
}

TEST(WrongFix, FindsACentimetreOffsetStretch) {
  // 3 cm E, -2 cm N, 4 cm H for 20 s: short-gps's wrong fix, here at its full size (as in the
  // pipeline's second smoothing, once the solution is no longer pulled towards it).
  const auto r = series(300, 1, 100, 20, 0.03, -0.02, 0.04);
  const WrongFixResult w = detect_wrong_fixes(r, {});
  int inside = 0, outside = 0;
  for (int k = 0; k < 300; ++k) (k >= 100 && k < 120 ? inside : outside) += w.suspect[static_cast<size_t>(k)];
  EXPECT_GE(inside, 17) << "of 20";  // the stretch's end epochs may be missed (half-window overlap)
  EXPECT_LE(outside, 2);
  EXPECT_EQ(w.stretches, 1u);
}

// What the detection smoothing leaves when the wheels' curvature bias lets it bend towards a
// wrong fix: a smooth bulge (here 60 % of the offset, over about 50 s) is subtracted from every
// residual, so inside the stretch only 40 % of the offset remains and the good fixes on both sides
// show 1-2 cm the other way. The steps at the stretch's ends keep their full size.
TEST(WrongFix, FindsAStretchTheSmootherBentTowards) {
  auto r = series(300, 2, 150, 20, 0.03, -0.02, 0.04);
  for (int k = 0; k < 300; ++k) {
    const double x = (k - 160.0) / 15.0, bulge = 0.6 * std::exp(-0.5 * x * x);
    auto& e = r[static_cast<size_t>(k)];
    e.dE_m -= bulge * 0.03, e.dN_m -= bulge * -0.02, e.dH_m -= bulge * 0.04;
  }
  const WrongFixResult w = detect_wrong_fixes(r, {});
  int inside = 0, outside = 0;
  for (int k = 0; k < 300; ++k) (k >= 150 && k < 170 ? inside : outside) += w.suspect[static_cast<size_t>(k)];
  // A step is placed to about one epoch in noise, the widening covers one: 18 of 20 at worst.
  EXPECT_GE(inside, 18);
  EXPECT_LE(outside, 2) << "one epoch of widening on each side";
  EXPECT_EQ(w.stretches, 1u);
}

// Inside a stretch left out of a smoothing the smoothed chainage drifts with the odometer scale's
// walk: centimetres along-track, nothing across. No step may come of it.
TEST(WrongFix, AlongTrackDriftMakesNoStep) {
  auto r = series(300, 5);
  const double az = 0.7;  // north-east; along = (sin az, cos az), across = (cos az, -sin az)
  for (int k = 0; k < 300; ++k) {
    auto& e = r[static_cast<size_t>(k)];
    e.azimuth_rad = az;
    // 10 cm along-track from 150 to 170 s (the worst the pipeline showed), a sharp return after.
    const double along = (k >= 150 && k < 170) ? 0.005 * (k - 149) : 0.0;
    e.dE_m += along * std::sin(az), e.dN_m += along * std::cos(az);
  }
  EXPECT_EQ(detect_wrong_fixes(r, {}).suspects, 0u);
  // The same offset across-track is found.
  auto q = series(300, 5);
  for (auto& e : q) e.azimuth_rad = az;
  for (int k = 150; k < 170; ++k) {
    auto& e = q[static_cast<size_t>(k)];
    e.dE_m += 0.035 * std::cos(az), e.dN_m -= 0.035 * std::sin(az);
  }
  EXPECT_GE(detect_wrong_fixes(q, {}).suspects, 18u);
}

// One step without a return (an offset from some epoch to the end of the series, or from an
// outage to the end): either side could be wrong, nothing is flagged; and no window reaches
// across an outage, so an offset that begins right after one is not paired with anything before.
TEST(WrongFix, UnpairedStepsAndOutagesAreNotFlagged) {
  const auto tail = series(300, 6, 200, 100, 0.03, -0.02, 0.04);
  const WrongFixResult a = detect_wrong_fixes(tail, {});
  EXPECT_EQ(a.suspects, 0u);
  EXPECT_GE(a.steps, 1u);
  auto gap = series(300, 7, 120, 30, 0.03, -0.02, 0.04);
  for (int k = 100; k < 120; ++k) gap[static_cast<size_t>(k)].valid = false;  // 20 s outage before the offset
  const WrongFixResult b = detect_wrong_fixes(gap, {});
  EXPECT_EQ(b.suspects, 0u) << "the offset's start is the outage's end: no step to pair";
}

TEST(WrongFix, NoSuspectsInThreeHoursOfGoodFixes) {
  // 3 h at 1 Hz, three seeds (32 400 fixes): the false alarm rate must be near zero. A false
  // suspect costs one fix, which the neighbours replace; 10 in 9 hours (0.03 %) is the bound,
  // about what chi2 = 25 on ~10 000 effectively independent windows lets through.
  std::size_t total = 0;
  for (unsigned seed = 10; seed < 13; ++seed) total += detect_wrong_fixes(series(10800, seed), {}).suspects;
  EXPECT_LE(total, 10u);
}

TEST(WrongFix, IgnoresInvalidEpochsAndShortSeries) {
  auto r = series(300, 3, 100, 20, 0.03, -0.02, 0.04);
  for (int k = 0; k < 300; k += 7) r[static_cast<size_t>(k)].valid = false;
  r[50].dE_m = NAN;
  r[51].sigma_h_m = 0;
  const WrongFixResult w = detect_wrong_fixes(r, {});
  for (int k = 0; k < 300; k += 7) EXPECT_EQ(w.suspect[static_cast<size_t>(k)], 0);
  EXPECT_EQ(w.suspect[50], 0);
  EXPECT_GE(w.suspects, 12u);
  const auto few = series(10, 4, 2, 5, 0.05, 0, 0);
  EXPECT_EQ(detect_wrong_fixes(few, {}).suspects, 0u);  // too short to judge
  WrongFixParams off;
  off.enabled = false;
  EXPECT_EQ(detect_wrong_fixes(r, off).suspects, 0u);
}

}  // namespace
}  // namespace trolley::estimation
