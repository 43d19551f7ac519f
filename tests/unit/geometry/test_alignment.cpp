// Alignment geometry against independent computations: clothoids against a composite Simpson
// integration of (sin az, cos az) written here, arcs against the closed-form circle, vertical
// arcs against the parabola, stationing by round trip.
#include <gtest/gtest.h>

#include <cmath>

#include "processing/geometry/alignment.hpp"

namespace trolley::geometry {
namespace {

// Independent reference: azimuth along a spec computed from the curvature definition
// (piecewise linear curvature), position by composite Simpson over `steps` intervals/element.
struct Ref {
  double E, N, az;
};
Ref reference_point(const AlignmentSpec& spec, double s_target) {
  double E = spec.start_E_m, N = spec.start_N_m, az = spec.start_azimuth_rad, s = spec.start_chainage_m;
  for (const HElement& el : spec.elements) {
    double k0 = 0, k1 = 0;
    if (el.kind == HElement::Arc) k0 = k1 = 1.0 / el.radius_m;
    if (el.kind == HElement::Clothoid) {
      k0 = el.radius_start_m == 0 ? 0 : 1.0 / el.radius_start_m;
      k1 = el.radius_end_m == 0 ? 0 : 1.0 / el.radius_end_m;
    }
    const double L = std::min(el.length_m, s_target - s);
    if (L <= 0) break;
    const double c = (k1 - k0) / el.length_m;
    auto theta = [&](double u) { return az + k0 * u + 0.5 * c * u * u; };
    const int n = 20000;  // even
    const double h = L / n;
    double sE = 0, sN = 0;
    for (int i = 0; i <= n; ++i) {
      const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
      sE += w * std::sin(theta(i * h));
      sN += w * std::cos(theta(i * h));
    }
    E += sE * h / 3.0;
    N += sN * h / 3.0;
    az = theta(L);
    s += L;
  }
  return {E, N, az};
}

AlignmentSpec sample_spec() {
  AlignmentSpec s;
  s.start_chainage_m = 1000.0;
  s.start_E_m = 2600000.0;
  s.start_N_m = 1200000.0;
  s.start_azimuth_rad = 0.3;
  s.elements = {{HElement::Line, 50.0, 0, 0, 0},
                {HElement::Clothoid, 80.0, 0, 0, 250.0},
                {HElement::Arc, 120.0, 250.0, 0, 0},
                {HElement::Clothoid, 60.0, 0, 250.0, -400.0},  // reverse curve through zero
                {HElement::Clothoid, 90.0, 0, 40.0, 15.0},    // tight compound spiral (~4 rad)
                {HElement::Line, 30.0, 0, 0, 0}};
  return s;
}

TEST(GeometryClothoid, MatchesIndependentSimpsonIntegrationTo1e9m) {
  std::string err;
  const AlignmentSpec spec = sample_spec();
  auto a = Alignment::build(spec, err);
  ASSERT_TRUE(a) << err;
  // 1e-9 m is the bound; the Simpson reference with 20000 intervals per element is
  // accurate to ~1e-12 m here (error ~ L h^4 max|f''''| / 180), so the comparison tests the
  // library, not the reference.
  for (double s = 1000.0; s <= a->end_chainage(); s += 7.3) {
    const HPoint p = a->point(s);
    const Ref r = reference_point(spec, s);
    EXPECT_NEAR(p.E_m, r.E, 1e-9) << "s=" << s;
    EXPECT_NEAR(p.N_m, r.N, 1e-9) << "s=" << s;
    EXPECT_NEAR(p.azimuth_rad, r.az, 1e-12) << "s=" << s;
  }
}

TEST(GeometryClothoid, CurvatureIsLinearAndContinuous) {
  std::string err;
  auto a = Alignment::build(sample_spec(), err);
  ASSERT_TRUE(a);
  EXPECT_NEAR(a->point(1050.0 + 40.0).curvature_per_m, 0.5 / 250.0, 1e-15);
  EXPECT_NEAR(a->curvature(1050.0 + 80.0 + 60.0), 1.0 / 250.0, 1e-15);
  // Through the reverse clothoid: 1/250 -> -1/400 linearly, zero crossing where expected.
  const double s0 = 1050.0 + 80.0 + 120.0;
  const double zero = s0 + 60.0 * (1.0 / 250.0) / (1.0 / 250.0 + 1.0 / 400.0);
  EXPECT_NEAR(a->curvature(zero), 0.0, 1e-15);
}

TEST(GeometryArc, LiesOnTheClosedFormCircle) {
  AlignmentSpec s;
  s.start_E_m = 100.0;
  s.start_N_m = 200.0;
  s.start_azimuth_rad = 0.0;  // north
  s.elements = {{HElement::Arc, 300.0, 150.0, 0, 0}};  // right curve: centre east of the start
  std::string err;
  auto a = Alignment::build(s, err);
  ASSERT_TRUE(a);
  for (double u = 0; u <= 300.0; u += 10.0) {
    const HPoint p = a->point(u);
    // Closed form: centre (250, 200); angle u/R clockwise from west.
    EXPECT_NEAR(p.E_m, 250.0 - 150.0 * std::cos(u / 150.0), 1e-9);
    EXPECT_NEAR(p.N_m, 200.0 + 150.0 * std::sin(u / 150.0), 1e-9);
    EXPECT_NEAR(p.azimuth_rad, u / 150.0, 1e-12);
  }
}

TEST(GeometryStation, RoundTripsOffsetPoints) {
  std::string err;
  auto a = Alignment::build(sample_spec(), err);
  ASSERT_TRUE(a);
  for (double s = 1005.0; s < a->end_chainage() - 5.0; s += 23.7) {
    for (double off : {-1.2, 0.0, 0.7}) {
      const HPoint p = a->point(s);
      const double E = p.E_m + off * std::cos(p.azimuth_rad);
      const double N = p.N_m - off * std::sin(p.azimuth_rad);
      const Station st = a->station(E, N);
      EXPECT_NEAR(st.chainage_m, s, 1e-8) << s << " " << off;
      EXPECT_NEAR(st.offset_m, off, 1e-8) << s << " " << off;
    }
  }
}

TEST(GeometryProfile, VerticalArcIsTheParabola) {
  AlignmentSpec s;
  s.elements = {{HElement::Line, 1000.0, 0, 0, 0}};
  s.start_H_m = 400.0;
  s.start_grade = 0.010;
  s.grades = {{500.0, -0.005, 4000.0}};  // L = 4000 * 0.015 = 60 m, from 470 to 530
  std::string err;
  auto a = Alignment::build(s, err);
  ASSERT_TRUE(a) << err;
  EXPECT_NEAR(a->height(300.0), 403.0, 1e-12);
  EXPECT_NEAR(a->height(800.0), 400.0 + 5.0 - 0.005 * 300.0, 1e-12);
  // Inside the arc: tangent height minus x^2 / (2R), x from the arc start.
  EXPECT_NEAR(a->height(500.0), 405.0 - 30.0 * 30.0 / 8000.0, 1e-12);
  EXPECT_NEAR(a->gradient(500.0), 0.0025, 1e-12);
  EXPECT_NEAR(a->vertical_curvature(500.0), -1.0 / 4000.0, 1e-15);
  EXPECT_NEAR(a->height(530.0), 405.0 - 0.005 * 30.0, 1e-12);  // back on the tangent
}

TEST(GeometryProfile, CantRampsLinearly) {
  AlignmentSpec s;
  s.elements = {{HElement::Line, 500.0, 0, 0, 0}};
  s.cant = {{100.0, 0.0}, {160.0, 90.0}, {300.0, 90.0}, {330.0, 0.0}};
  std::string err;
  auto a = Alignment::build(s, err);
  ASSERT_TRUE(a);
  EXPECT_DOUBLE_EQ(a->cant_mm(50.0), 0.0);
  EXPECT_NEAR(a->cant_mm(130.0), 45.0, 1e-12);
  EXPECT_NEAR(a->cant_rate_mm_per_m(130.0), 1.5, 1e-12);
  EXPECT_NEAR(a->cant_mm(320.0), 30.0, 1e-12);
  EXPECT_DOUBLE_EQ(a->cant_mm(400.0), 0.0);
}

TEST(GeometryBuild, RejectsBadSpecs) {
  std::string err;
  AlignmentSpec s;
  EXPECT_FALSE(Alignment::build(s, err));
  s.elements = {{HElement::Arc, 10.0, 0.0, 0, 0}};
  EXPECT_FALSE(Alignment::build(s, err));
  EXPECT_NE(err.find("elements[0]"), std::string::npos);
  s.elements = {{HElement::Line, 100.0, 0, 0, 0}};
  s.cant = {{10.0, 0.0}, {5.0, 1.0}};
  EXPECT_FALSE(Alignment::build(s, err));
}

TEST(GeometrySeries, HeadingIntegralMatchesQuadrature) {
  // Direct Simpson of exp(i(a t + b t^2)) for a span at the series' limit.
  const double a = 0.002, b = 1e-5, T = 60.0;
  double re = 0, im = 0;
  heading_integral(a, b, T, re, im);
  const int n = 20000;
  double sr = 0, si = 0;
  for (int i = 0; i <= n; ++i) {
    const double t = T * i / n, w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
    sr += w * std::cos(a * t + b * t * t);
    si += w * std::sin(a * t + b * t * t);
  }
  EXPECT_NEAR(re, sr * T / n / 3, 1e-11);
  EXPECT_NEAR(im, si * T / n / 3, 1e-11);
}

}  // namespace
}  // namespace trolley::geometry
