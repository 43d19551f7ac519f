// trolley::models — inclinometer, gauge, odometer and reduction models (thesis 4.4-4.6, 5.3.2,
// 5.3.5). GPS and projections live in gps.cpp (GeographicLib).
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

#include "processing/models/gauge.hpp"
#include "processing/models/inclinometer.hpp"
#include "processing/models/odometer.hpp"
#include "processing/models/reduction.hpp"
#include "processing/numeric/numeric.hpp"

namespace trolley::models {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using numeric::kPi;
}  // namespace

// ---- inclinometer ----------------------------------------------------------------------------

Inclinations collimate(const Inclinations& m, const Collimation& c) {
  // (4.3): shear to an orthogonal intermediate frame, then (4.4): rotate by delta.
  const double beta_p = m.beta_rad / std::sin(c.epsilon_rad) + m.alpha_rad / std::tan(c.epsilon_rad);
  const double alpha_p = m.alpha_rad;
  const double cd = std::cos(c.delta_rad), sd = std::sin(c.delta_rad);
  return {alpha_p * cd + beta_p * sd, -alpha_p * sd + beta_p * cd};
}

void collimate(Eigen::VectorXd& alpha_rad, Eigen::VectorXd& beta_rad, const Collimation& c) {
  const Eigen::Index n = std::min(alpha_rad.size(), beta_rad.size());
  for (Eigen::Index i = 0; i < n; ++i) {
    const Inclinations r = collimate({alpha_rad(i), beta_rad(i)}, c);
    alpha_rad(i) = r.alpha_rad;
    beta_rad(i) = r.beta_rad;
  }
}

Eigen::VectorXd response_time_correct(const Eigen::VectorXd& inclination_rad, const Eigen::VectorXd& rate_rad_s,
                                      double response_time_s) {
  const Eigen::Index n = std::min(inclination_rad.size(), rate_rad_s.size());
  return inclination_rad.head(n) + response_time_s * rate_rad_s.head(n);  // (4.36)
}

Eigen::VectorXd nuisance_correct(const Eigen::VectorXd& inclination_rad, const Eigen::VectorXd& acceleration_m_s2,
                                 double gravity_m_s2) {
  const Eigen::Index n = std::min(inclination_rad.size(), acceleration_m_s2.size());
  return inclination_rad.head(n) - acceleration_m_s2.head(n) / gravity_m_s2;  // (4.31)
}

double centripetal_left_m_s2(double speed_m_s, double curvature_per_m) {
  return -speed_m_s * speed_m_s * curvature_per_m;
}

Attitude attitude_from_inclinations(double alpha_rad, double beta_rad) {
  const double sa = std::sin(alpha_rad), sb = std::sin(beta_rad);
  const double q = 1.0 - sa * sa - sb * sb;
  Attitude a;
  a.roll_rad = q > 0.0 ? std::atan2(sb, std::sqrt(q)) : kNaN;  // (4.41)
  a.pitch_rad = -alpha_rad;                                     // (4.42)
  return a;
}

// ---- gauge -----------------------------------------------------------------------------------

double gauge_base_m(const GaugeGeometry& g, double temperature_c) {
  if (!std::isfinite(temperature_c)) return g.base_m;
  return g.base_m * (1.0 + g.dilatation_per_c * (temperature_c - g.calibration_temperature_c));
}

GaugeColumns gauge_from_levers(const Eigen::VectorXd& zeta_left_rad, const Eigen::VectorXd& zeta_right_rad,
                               const Eigen::VectorXd& temperature_c, const GaugeGeometry& g, ReferenceRail reference) {
  const Eigen::Index n = std::min(zeta_left_rad.size(), zeta_right_rad.size());
  GaugeColumns out;
  out.gauge_m.resize(n);
  out.centre_y_m.resize(n);
  out.axis_y_m.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = temperature_c.size() == 0 ? kNaN
                     : temperature_c.size() == 1 ? temperature_c(0)
                     : i < temperature_c.size()  ? temperature_c(i)
                                                 : kNaN;
    const double b = gauge_base_m(g, t);
    const double pl = g.lever_left_m * std::sin(zeta_left_rad(i));     // (4.44), +y
    const double pr = -g.lever_right_m * std::sin(zeta_right_rad(i));  // (4.46), -y outwards
    out.gauge_m(i) = b + (pl - pr);                                    // (4.53)
    out.centre_y_m(i) = 0.5 * (pl + pr);                               // (4.49)
    out.axis_y_m(i) = reference == ReferenceRail::Left ? 0.5 * (b - g.nominal_gauge_m) + pl    // (4.50)
                                                       : -0.5 * (b - g.nominal_gauge_m) + pr;  // (4.52)
  }
  return out;
}

// ---- odometer --------------------------------------------------------------------------------

OdometerPath odometer_path(const Eigen::VectorXd& net_counts_left, const Eigen::VectorXd& net_counts_right,
                           const OdometerGeometry& g, double l0_m) {
  const Eigen::Index n = std::min(net_counts_left.size(), net_counts_right.size());
  OdometerPath p;
  p.left_m.resize(n);
  p.right_m.resize(n);
  p.centre_m.resize(n);
  if (n == 0) return p;
  const double kl = 2.0 * kPi * g.wheel_radius_left_m / g.counts_per_rev;
  const double kr = 2.0 * kPi * g.wheel_radius_right_m / g.counts_per_rev;
  for (Eigen::Index i = 0; i < n; ++i) {
    p.left_m(i) = kl * (net_counts_left(i) - net_counts_left(0));
    p.right_m(i) = kr * (net_counts_right(i) - net_counts_right(0));
    p.centre_m(i) = 0.5 * (p.left_m(i) + p.right_m(i)) + l0_m;  // (4.55)
  }
  return p;
}

RunDirection run_direction(const Eigen::VectorXd& path_m) {
  if (path_m.size() < 2) return RunDirection::Standstill;
  const double a = path_m(0), b = path_m(path_m.size() - 1);
  return a < b ? RunDirection::Along : a > b ? RunDirection::Against : RunDirection::Standstill;
}

std::vector<Pass> split_passes(const Eigen::VectorXd& path_m, const PassParams& params) {
  std::vector<Pass> passes;
  const std::size_t n = static_cast<std::size_t>(path_m.size());
  if (n == 0) return passes;
  const double h = std::max(params.min_pass_m, 0.0);
  auto x = [&](std::size_t i) { return path_m(static_cast<Eigen::Index>(i)); };
  auto close = [&](std::size_t first, std::size_t last, int dir) {
    Pass p{first, last, dir > 0 ? RunDirection::Along : RunDirection::Against, x(first), x(last)};
    if (std::fabs(p.end_m - p.start_m) >= h && last > first) passes.push_back(p);
  };
  int dir = 0;
  std::size_t start = 0, imin = 0, imax = 0, ext = 0;
  for (std::size_t i = 1; i < n; ++i) {
    const double v = x(i);
    if (!std::isfinite(v)) continue;
    if (dir == 0) {
      if (v < x(imin)) imin = i;
      if (v > x(imax)) imax = i;
      if (v - x(imin) >= h && h > 0.0) { dir = 1; ext = imax; }
      else if (x(imax) - v >= h && h > 0.0) { dir = -1; ext = imin; }
      continue;
    }
    if (dir > 0) {
      if (v >= x(ext)) ext = i;
      else if (x(ext) - v >= h) {  // reversal at the maximum
        close(start, ext, 1);
        start = ext;
        dir = -1;
        std::size_t e2 = ext;
        for (std::size_t j = ext; j <= i; ++j) if (x(j) <= x(e2)) e2 = j;
        ext = e2;
      }
    } else {
      if (v <= x(ext)) ext = i;
      else if (v - x(ext) >= h) {  // reversal at the minimum
        close(start, ext, -1);
        start = ext;
        dir = 1;
        std::size_t e2 = ext;
        for (std::size_t j = ext; j <= i; ++j) if (x(j) >= x(e2)) e2 = j;
        ext = e2;
      }
    }
  }
  if (dir != 0) close(start, n - 1, dir);
  return passes;
}

std::vector<uint8_t> clip_borders(const Eigen::VectorXd& path_m, const Pass& pass, double clip_m) {
  std::vector<uint8_t> ok(static_cast<std::size_t>(path_m.size()), 0);
  for (std::size_t j = pass.first; j <= pass.last && j < ok.size(); ++j) {
    const double v = path_m(static_cast<Eigen::Index>(j));
    ok[j] = std::isfinite(v) && std::fabs(v - pass.start_m) >= clip_m && std::fabs(v - pass.end_m) >= clip_m ? 1 : 0;
  }
  return ok;
}

// ---- reduction -------------------------------------------------------------------------------

Eigen::Matrix3d R_body_to_grid(double roll_rad, double pitch_rad, double azimuth_rad) {
  const double co = std::cos(roll_rad), so = std::sin(roll_rad);
  const double cp = std::cos(pitch_rad), sp = std::sin(pitch_rad);
  const double th = kPi / 2.0 - azimuth_rad;
  const double ct = std::cos(th), st = std::sin(th);
  Eigen::Matrix3d Rx, Ry, Rz;
  Rx << 1, 0, 0, 0, co, -so, 0, so, co;  // (3.35)
  Ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;  // (3.36)
  Rz << ct, -st, 0, st, ct, 0, 0, 0, 1;  // (3.37)
  return Rz * Ry * Rx;                   // (3.34)
}

Eigen::Vector3d reduce_to_centre_line(const Eigen::Vector3d& sensor_grid_m, const Eigen::Matrix3d& R,
                                      const Eigen::Vector3d& centre_body_m, const Eigen::Vector3d& sensor_body_m) {
  return sensor_grid_m + R * (centre_body_m - sensor_body_m);  // (5.19)
}

double azimuth_from_rates(double dE, double dN) {
  if (dE == 0.0 && dN == 0.0) return kNaN;
  return std::atan2(dE, dN);  // (5.20)
}

double curvature_from_rates(double dE, double dN, double d2E, double d2N) {
  const double v2 = dE * dE + dN * dN;
  if (!(v2 > 0.0)) return kNaN;
  return (dN * d2E - dE * d2N) / (v2 * std::sqrt(v2));  // (5.22)
}

Eigen::MatrixX3d reduce_to_centre_line(const Eigen::MatrixX3d& sensor_grid_m, const Eigen::VectorXd& roll_rad,
                                       const Eigen::VectorXd& pitch_rad, const Eigen::VectorXd& azimuth_rad,
                                       const Eigen::VectorXd& centre_y_m, const Eigen::Vector3d& sensor_body_m) {
  const Eigen::Index n = std::min({sensor_grid_m.rows(), roll_rad.size(), pitch_rad.size(), azimuth_rad.size(),
                                   centre_y_m.size()});
  Eigen::MatrixX3d out(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Matrix3d R = R_body_to_grid(roll_rad(i), pitch_rad(i), azimuth_rad(i));
    out.row(i) = reduce_to_centre_line(sensor_grid_m.row(i).transpose(), R, Eigen::Vector3d(0.0, centre_y_m(i), 0.0),
                                       sensor_body_m)
                     .transpose();
  }
  return out;
}

}  // namespace trolley::models
