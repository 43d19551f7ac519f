// Tests of trolley::models against closed forms of the thesis and independent constructions.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>

#include "processing/models/gauge.hpp"
#include "processing/models/gps.hpp"
#include "processing/models/inclinometer.hpp"
#include "processing/models/odometer.hpp"
#include "processing/models/reduction.hpp"

namespace trolley::models {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(Inclinometer, CollimationIdentityAndInverseOfForwardModel) {
  const Inclinations m{0.025, 0.08};
  const Inclinations id = collimate(m, {});
  EXPECT_NEAR(id.alpha_rad, m.alpha_rad, 1e-15);
  EXPECT_NEAR(id.beta_rad, m.beta_rad, 1e-15);
  // Forward model built independently: true (alpha, beta) in the body frame; the sensor axes are
  // the body axes rotated by delta, the beta axis sheared to the angle epsilon from the alpha axis.
  // In the (x', y') frame of (4.4): alpha' = a cos d - b sin d, beta' = a sin d + b cos d; the
  // sheared reading (4.3 inverted): alpha~ = alpha', beta~ = sin(eps) beta' - cos(eps) alpha'.
  const double d = 0.017, eps = kPi / 2 - 0.012, a = 0.025, b = 0.0667;
  const double ap = a * std::cos(d) - b * std::sin(d), bp = a * std::sin(d) + b * std::cos(d);
  const Inclinations meas{ap, std::sin(eps) * bp - std::cos(eps) * ap};
  const Inclinations back = collimate(meas, {d, eps});
  EXPECT_NEAR(back.alpha_rad, a, 1e-15);
  EXPECT_NEAR(back.beta_rad, b, 1e-15);
  // (4.7): for small angles d alpha = beta~ d delta, the thesis's 25 per mil / 130 mm / 1 deg example.
  const Inclinations e2 = collimate({0.025, 0.13 / 1.5}, {kPi / 180, kPi / 2});
  EXPECT_NEAR(e2.alpha_rad - 0.025, 0.13 / 1.5 * kPi / 180, 2e-5);  // first order
}

TEST(Inclinometer, ResponseTimeAndNuisanceCorrections) {
  Eigen::VectorXd a(2), r(2), acc(2);
  a << 0.010, 0.020;
  r << 0.001, -0.002;  // rad/s
  const Eigen::VectorXd u = response_time_correct(a, r, 0.3);  // (4.36)
  EXPECT_DOUBLE_EQ(u(0), 0.010 + 0.0003);
  EXPECT_DOUBLE_EQ(u(1), 0.020 - 0.0006);
  acc << 0.2, -0.01;  // trolley activation 0.2 m/s^2 (4.4.5) -> 20.4 mrad
  const Eigen::VectorXd n = nuisance_correct(a, acc);  // (4.31)
  EXPECT_NEAR(n(0), 0.010 - 0.2 / 9.80665, 1e-15);
  EXPECT_NEAR(n(1), 0.020 + 0.01 / 9.80665, 1e-15);
  // 4.4.5: 1.5 m/s on R = 200 m -> 0.011 m/s^2 lateral, ~1 mrad.
  EXPECT_NEAR(std::fabs(centripetal_left_m_s2(1.5, 1.0 / 200)) / kGravity_m_s2, 1.15e-3, 1e-5);
}

TEST(Inclinometer, RollPitchFromInclinationsAgreeWithRotationMatrix) {
  // Independent: take roll and pitch, build R_body_to_grid (3.34), read the inclinations as the
  // elevation of the body x and y axes: sin alpha = z of body x, sin beta = -z of body y
  // (right-down positive). (4.41)-(4.42) must return the roll and pitch.
  for (double roll : {0.0, 0.0667, -0.12})
    for (double pitch : {0.0, -0.05, 0.03}) {
      const Eigen::Matrix3d R = R_body_to_grid(roll, pitch, 0.7);
      const double alpha = std::asin(R(2, 0)), beta = std::asin(R(2, 1));
      const Attitude at = attitude_from_inclinations(alpha, beta);
      EXPECT_NEAR(at.pitch_rad, pitch, 1e-14);
      EXPECT_NEAR(at.roll_rad, roll, 1e-14);
    }
  // 4.4.6 quotes "1 mrad" between roll and inclination for 200 mm cant and 50 per mil; the exact
  // (4.41) gives 0.17 mrad there (beta = asin(cos(phi) sin(omega)) from the rotation above), so
  // the thesis's figure is an upper bound: positive and below 1 mrad.
  const double beta = std::asin(0.2 / 1.5);
  const Attitude big = attitude_from_inclinations(0.05, beta);
  EXPECT_GT(big.roll_rad - beta, 0.0);
  EXPECT_LT(big.roll_rad - beta, 1e-3);
  EXPECT_TRUE(std::isnan(attitude_from_inclinations(1.2, 1.2).roll_rad));
  EXPECT_NEAR(cant_mm(15.0 * kPi / 180), 388.2, 0.05);  // Table 4-4
}

TEST(Gauge, LeversBaseTemperatureCentreAndAxis) {
  GaugeGeometry g;  // b 1.400, s 0.15, g0 1.435, 20 deg C, 23 ppm
  Eigen::VectorXd zl(2), zr(2), t(1);
  // Deflections giving 17.5 mm on each side: centred trolley on standard gauge.
  const double z = std::asin(0.0175 / 0.15);
  zl << z, std::asin(0.0275 / 0.15);
  zr << z, std::asin(0.0075 / 0.15);  // trolley 10 mm towards the right rail: left lever out more
  t << 20.0;
  const GaugeColumns c = gauge_from_levers(zl, zr, t, g);
  EXPECT_NEAR(c.gauge_m(0), 1.435, 1e-12);  // (4.53)
  EXPECT_NEAR(c.gauge_m(1), 1.435, 1e-12);
  EXPECT_NEAR(c.centre_y_m(0), 0.0, 1e-12);  // (4.49)
  EXPECT_NEAR(c.centre_y_m(1), 0.010, 1e-12);  // centre line 10 mm to the left of the body origin
  // (4.50): left reference rail, axis = running edge of the left rail - g0/2 = the centre here.
  EXPECT_NEAR(c.axis_y_m(1), 0.5 * (1.4 - 1.435) + 0.0275, 1e-12);
  EXPECT_NEAR(c.axis_y_m(1), 0.010, 1e-12);
  const GaugeColumns r = gauge_from_levers(zl, zr, t, g, ReferenceRail::Right);
  EXPECT_NEAR(r.axis_y_m(1), 0.010, 1e-12);  // (4.52) on an exact gauge both rails agree
  // 4.5.1: 30 deg C above calibration -> about 1 mm longer base.
  t << 50.0;
  EXPECT_NEAR(gauge_from_levers(zl, zr, t, g).gauge_m(0) - 1.435, 1.4 * 23e-6 * 30, 1e-12);
  EXPECT_NEAR(gauge_base_m(g, 50.0) - 1.4, 0.966e-3, 1e-6);
}

TEST(Odometer, PathDirectionPassesAndClipping) {
  OdometerGeometry g;  // r = 62.5 mm, 8000 counts: 0.0491 mm per count
  const double per = 2 * kPi * 0.0625 / 8000;
  // Forward 20 m, back 12 m, forward again 5 m; the wheels differ slightly (curve).
  std::vector<double> path;
  for (int i = 0; i <= 200; ++i) path.push_back(0.1 * i);
  for (int i = 1; i <= 120; ++i) path.push_back(20.0 - 0.1 * i);
  for (int i = 1; i <= 50; ++i) path.push_back(8.0 + 0.1 * i);
  const Eigen::Index n = static_cast<Eigen::Index>(path.size());
  Eigen::VectorXd cl(n), cr(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    cl(i) = std::round((path[static_cast<std::size_t>(i)] * 1.001) / per) + 1000;
    cr(i) = std::round((path[static_cast<std::size_t>(i)] * 0.999) / per) - 77;
  }
  const OdometerPath p = odometer_path(cl, cr, g, 100.0);
  EXPECT_NEAR(p.centre_m(200), 120.0, 2 * per);  // (4.55): the mean of both wheels plus l0
  EXPECT_NEAR(p.left_m(200) - p.right_m(200), 0.04, 2 * per);  // both wheels kept
  EXPECT_EQ(run_direction(p.centre_m), RunDirection::Along);
  const auto passes = split_passes(p.centre_m);
  ASSERT_EQ(passes.size(), 3u);
  EXPECT_EQ(passes[0].direction, RunDirection::Along);
  EXPECT_EQ(passes[0].last, 200u);  // the turning point
  EXPECT_EQ(passes[1].first, 200u);
  EXPECT_EQ(passes[1].direction, RunDirection::Against);
  EXPECT_EQ(passes[1].last, 320u);
  EXPECT_EQ(passes[2].direction, RunDirection::Along);
  EXPECT_NEAR(passes[2].end_m - passes[2].start_m, 5.0, 2 * per);
  const auto ok = clip_borders(p.centre_m, passes[0], 2.0);
  EXPECT_EQ(ok[0], 0);
  EXPECT_EQ(ok[19], 0);   // 1.9 m
  EXPECT_EQ(ok[21], 1);   // 2.1 m
  EXPECT_EQ(ok[185], 0);  // within 2 m of the end
  EXPECT_EQ(ok[250], 0);  // other pass
  // Jitter while standing never makes a pass.
  Eigen::VectorXd still(100);
  for (int i = 0; i < 100; ++i) still(i) = 0.01 * std::sin(i);
  EXPECT_TRUE(split_passes(still).empty());
}

TEST(Gps, WeightsFromQualityAndDop) {
  const GpsSigma f = gps_sigma(solution_from_pjk_quality(3), 2.1);  // Table 4-6 example
  EXPECT_TRUE(f.usable);
  EXPECT_DOUBLE_EQ(f.horizontal_m, 0.008);
  EXPECT_DOUBLE_EQ(f.vertical_m, 0.020);
  EXPECT_FALSE(f.deweighted);
  EXPECT_DOUBLE_EQ(gps_sigma(solution_from_gga_quality(5), 1.0).horizontal_m, 5.0);
  EXPECT_DOUBLE_EQ(gps_sigma(solution_from_gga_quality(1), 1.0).vertical_m, 150.0);
  const GpsSigma d = gps_sigma(GpsSolution::Fixed, 8.5);
  EXPECT_TRUE(d.deweighted);
  EXPECT_GT(d.horizontal_m, 0.008);
  EXPECT_FALSE(gps_sigma(GpsSolution::Fixed, 8.0).deweighted);  // "exceeding eight"
  EXPECT_FALSE(gps_sigma(solution_from_gga_quality(0), 1.0).usable);
  EXPECT_FALSE(gps_sigma(solution_from_pjk_quality(9), 1.0).usable);
}

TEST(Gps, ProjectionsAgainstPublishedValues) {
  // UTM: the example of GeographicLib's GeoConvert documentation, "33.3 44.4" -> "38n 444140.54
  // 3684706.36".
  ProjectionSpec utm;
  utm.kind = ProjectionSpec::Kind::Utm;
  const GridProjection pu(utm);
  const Eigen::Vector3d u = pu.forward(33.3, 44.4, 50.0);
  EXPECT_NEAR(u.x(), 444140.54, 0.01);
  EXPECT_NEAR(u.y(), 3684706.36, 0.01);
  EXPECT_EQ(u.z(), 50.0);
  // Transverse Mercator on the central meridian: easting = false easting, northing = k0 * the
  // meridian arc (WGS84 arc to 45 deg: 4984944.378 m).
  ProjectionSpec tm;
  tm.lon0_deg = 9.0;
  const GridProjection pt(tm);
  const Eigen::Vector3d t = pt.forward(45.0, 9.0, 0.0);
  EXPECT_NEAR(t.x(), 500000.0, 1e-6);
  EXPECT_NEAR(t.y(), 0.9996 * 4984944.378, 0.01);
  // Local Cartesian: 1/3600 deg north of the origin is ~30.9 m north (M(47 deg) ~ 6.37e6 m).
  ProjectionSpec lc;
  lc.kind = ProjectionSpec::Kind::LocalCartesian;
  lc.origin_lat_deg = 47.0;
  lc.origin_lon_deg = 8.0;
  const GridProjection pl(lc);
  const Eigen::Vector3d l = pl.forward(47.0 + 1.0 / 3600, 8.0, 0.0);
  EXPECT_NEAR(l.x(), 0.0, 1e-6);
  EXPECT_NEAR(l.y(), 30.88, 0.05);
  EXPECT_TRUE(std::isnan(pt.forward(NAN, 9.0, 0.0).x()));
  ProjectionSpec badk;
  badk.k0 = 0.0;
  EXPECT_THROW(GridProjection{badk}, std::invalid_argument);
}

TEST(Gps, GeoidAlongTrackLinearInChainage) {
  const GeoidAlongTrack g({{100.0, 450.0, 400.0}, {0.0, 449.0, 400.0}, {300.0, 452.0, 400.0}});
  EXPECT_DOUBLE_EQ(g.undulation_m(0.0), 49.0);
  EXPECT_DOUBLE_EQ(g.undulation_m(50.0), 49.5);
  EXPECT_DOUBLE_EQ(g.undulation_m(200.0), 51.0);
  EXPECT_DOUBLE_EQ(g.undulation_m(-10.0), 49.0);  // held beyond the ends
  EXPECT_DOUBLE_EQ(g.undulation_m(400.0), 52.0);
  EXPECT_FALSE(g.inside(400.0));
  EXPECT_DOUBLE_EQ(g.orthometric_m(500.0, 50.0), 450.5);
  EXPECT_DOUBLE_EQ(GeoidAlongTrack({}).undulation_m(5.0), 0.0);
}

TEST(Reduction, RotationConventionsAndCentreLine) {
  // Heading north, level: body x -> north, body y (left) -> west (3.37).
  const Eigen::Matrix3d R = R_body_to_grid(0.0, 0.0, 0.0);
  EXPECT_TRUE(R.col(0).isApprox(Eigen::Vector3d(0, 1, 0), 1e-15));
  EXPECT_TRUE(R.col(1).isApprox(Eigen::Vector3d(-1, 0, 0), 1e-15));
  // Positive roll (right curve cant) lifts the left side; positive pitch lowers the nose.
  EXPECT_GT(R_body_to_grid(0.05, 0, 0)(2, 1), 0.0);
  EXPECT_LT(R_body_to_grid(0, 0.05, 0)(2, 0), 0.0);
  // Independent construction with Eigen's AngleAxis (active, counter-clockwise): the printed
  // matrices (3.35)-(3.37) are rotations by +omega about x, +phi about y and +(pi/2 - tau) about z.
  const double w = 0.0667, ph = -0.004, tau = 1.1;
  const Eigen::Matrix3d ref = (Eigen::AngleAxisd(kPi / 2 - tau, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(ph, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(w, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
  EXPECT_TRUE(R_body_to_grid(w, ph, tau).isApprox(ref, 1e-14));
  // (5.19): on 100 mm cant (right curve, right rail low) a mast of 1.2 m leans to the right, so the
  // centre line lies 80 mm to the LEFT of the antenna: heading north, left = west.
  const double beta = std::asin(0.1 / 1.5);
  const Eigen::Vector3d c = reduce_to_centre_line({1000, 2000, 500}, R_body_to_grid(beta, 0, 0), {0, 0, 0}, {0, 0, 1.2});
  EXPECT_NEAR(c.x() - 1000, -1.2 * std::sin(beta), 1e-12);
  EXPECT_NEAR(c.z() - 500, -1.2 * std::cos(beta), 1e-12);
}

TEST(Reduction, AzimuthAndCurvatureFromRates) {
  EXPECT_NEAR(azimuth_from_rates(1.0, 0.0), kPi / 2, 1e-15);  // moving east
  EXPECT_NEAR(azimuth_from_rates(0.0, -1.0), kPi, 1e-15);
  EXPECT_TRUE(std::isnan(azimuth_from_rates(0, 0)));
  // Circle of radius 250 m traversed clockwise (a right curve) at 1.2 m/s, at heading north:
  // velocity (0, v), acceleration v^2/R towards the east.
  const double v = 1.2, R = 250.0;
  EXPECT_NEAR(curvature_from_rates(0.0, v, v * v / R, 0.0), 1.0 / R, 1e-15);
  EXPECT_NEAR(curvature_from_rates(0.0, v, -v * v / R, 0.0), -1.0 / R, 1e-15);
}

}  // namespace
}  // namespace trolley::models
