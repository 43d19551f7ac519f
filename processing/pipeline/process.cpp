#include "processing/pipeline/process.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "processing/estimation/absolute_model.hpp"
#include "processing/estimation/wrong_fix.hpp"
#include "processing/filters/mad.hpp"
#include "processing/filters/noise.hpp"
#include "processing/filters/polyfir.hpp"
#include "processing/filters/reconstruct.hpp"
#include "processing/filters/sync.hpp"
#include "processing/models/gauge.hpp"
#include "processing/models/gps.hpp"
#include "processing/models/inclinometer.hpp"
#include "processing/models/odometer.hpp"
#include "processing/models/reduction.hpp"
#include "trolley/version.hpp"

namespace trolley::pipeline {
namespace {

using Eigen::VectorXd;
using estimation::StateVector;
constexpr double kPi = 3.14159265358979323846;
const double kNaN = std::nan("");
constexpr double kInf = std::numeric_limits<double>::infinity();

// To (-pi, pi]. Not a subtraction loop: a diverged azimuth (1e6 rad) must not cost seconds.
double wrap_pi(double a) {
  if (!std::isfinite(a)) return a;
  a = std::remainder(a, 2 * kPi);  // [-pi, pi]
  return a <= -kPi ? a + 2 * kPi : a;
}

VectorXd to_vec(const std::vector<double>& v) { return Eigen::Map<const VectorXd>(v.data(), static_cast<Eigen::Index>(v.size())); }

double median_step(const VectorXd& u) {
  if (u.size() < 2) return kNaN;
  std::vector<double> d(static_cast<size_t>(u.size() - 1));
  for (Eigen::Index i = 1; i < u.size(); ++i) d[static_cast<size_t>(i - 1)] = u[i] - u[i - 1];
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// local_poly_filter on every stride-th sample, linearly interpolated (by index) to all samples:
// for windows of many metres over 50 Hz samples the full filter costs O(n * window) per call
// (hours of a long run); a stride of 0.2 s keeps > 100 samples in a 20 m window.
VectorXd local_poly_strided(const VectorXd& u, const VectorXd& x, double half_window, int order,
                            filters::Derivative d, Eigen::Index stride) {
  const Eigen::Index n = std::min(u.size(), x.size());
  if (stride <= 1 || n < 2 * stride) return filters::local_poly_filter(u.head(n), x.head(n), half_window, order, d);
  const Eigen::Index m = (n - 1) / stride + 1;
  VectorXd us(m), xs(m);
  for (Eigen::Index j = 0; j < m; ++j) us[j] = u[j * stride], xs[j] = x[j * stride];
  const VectorXd ys = filters::local_poly_filter(us, xs, half_window, order, d);
  VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index j = std::min(i / stride, m - 1);
    const Eigen::Index a = j * stride;
    if (a == i || j + 1 >= m) {
      y[i] = a == i ? ys[j] : ys[m - 1];
      continue;
    }
    const double w = static_cast<double>(i - a) / static_cast<double>(stride);
    y[i] = ys[j] + w * (ys[j + 1] - ys[j]);
  }
  return y;
}

// Running median of x over +-half_window of the non-decreasing abscissa u, robust to stretches of
// outliers shorter than the half window: x is averaged in 1-unit bins first, the median is taken
// over the bin means and interpolated linearly back to the samples. NaN where no bin has data.
VectorXd running_median(const VectorXd& u, const VectorXd& x, double half_window) {
  const Eigen::Index n = std::min(u.size(), x.size());
  VectorXd y = VectorXd::Constant(n, kNaN);
  double lo = kInf, hi = -kInf;
  for (Eigen::Index i = 0; i < n; ++i)
    if (std::isfinite(u[i]) && std::isfinite(x[i])) lo = std::min(lo, u[i]), hi = std::max(hi, u[i]);
  if (!(hi >= lo)) return y;
  // One bin per unit: a diverged abscissa (a chainage of 1e9 m) gives no median, not bad_alloc.
  if (!(hi - lo < 1e7)) return y;
  const auto nb = static_cast<size_t>(std::floor(hi - lo)) + 1;
  std::vector<double> sum(nb, 0.0), cnt(nb, 0.0);
  for (Eigen::Index i = 0; i < n; ++i)
    if (std::isfinite(u[i]) && std::isfinite(x[i])) {
      const auto b = std::min(nb - 1, static_cast<size_t>(u[i] - lo));
      sum[b] += x[i], cnt[b] += 1.0;
    }
  std::vector<double> med(nb, kNaN), window;
  const auto hw = static_cast<size_t>(std::max(0.0, std::round(half_window)));
  for (size_t b = 0; b < nb; ++b) {
    window.clear();
    for (size_t c = b > hw ? b - hw : 0; c <= std::min(nb - 1, b + hw); ++c)
      if (cnt[c] > 0) window.push_back(sum[c] / cnt[c]);
    if (window.empty()) continue;
    const auto mid = window.begin() + static_cast<std::ptrdiff_t>(window.size() / 2);
    std::nth_element(window.begin(), mid, window.end());
    med[b] = *mid;
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(u[i])) continue;
    const double f = std::clamp(u[i] - lo - 0.5, 0.0, static_cast<double>(nb - 1));
    const auto a = static_cast<size_t>(f);
    const size_t b = std::min(a + 1, nb - 1);
    const double w = f - static_cast<double>(a);
    y[i] = std::isfinite(med[a]) && std::isfinite(med[b]) ? med[a] + w * (med[b] - med[a]) : std::isfinite(med[a]) ? med[a] : med[b];
  }
  return y;
}

// Linear interpolation of y(u) at x (u increasing); NaN outside.
double interp(const std::vector<double>& u, const std::vector<double>& y, double x) {
  if (u.empty() || x < u.front() || x > u.back()) return kNaN;
  auto it = std::lower_bound(u.begin(), u.end(), x);
  const size_t b = static_cast<size_t>(it - u.begin());
  if (b == 0) return y[0];
  const size_t a = b - 1;
  const double w = (x - u[a]) / (u[b] - u[a]);
  return y[a] + w * (y[b] - y[a]);
}

models::ProjectionSpec projection_from_manifest(const log::Manifest& m, const models::ProjectionSpec& fallback, bool& found) {
  found = false;
  models::ProjectionSpec p = fallback;
  const auto& ex = m.extras;
  if (!ex.is_object() || !ex.contains("projection") || !ex["projection"].is_object()) return p;
  const auto& j = ex["projection"];
  auto num = [&](const char* k, double& out) {
    if (j.contains(k) && j[k].is_number()) out = j[k].get<double>();
  };
  const std::string kind = j.value("kind", std::string("transverse-mercator"));
  p.kind = kind == "utm" ? models::ProjectionSpec::Kind::Utm
           : kind == "local" ? models::ProjectionSpec::Kind::LocalCartesian
                             : models::ProjectionSpec::Kind::TransverseMercator;
  num("lon0_deg", p.lon0_deg);
  num("lat0_deg", p.lat0_deg);
  num("k0", p.k0);
  num("false_easting_m", p.false_easting_m);
  num("false_northing_m", p.false_northing_m);
  num("a_m", p.a_m);
  num("f", p.f);
  num("origin_lat_deg", p.origin_lat_deg);
  num("origin_lon_deg", p.origin_lon_deg);
  num("origin_h_m", p.origin_h_m);
  if (j.contains("utm_zone") && j["utm_zone"].is_number_integer()) p.utm_zone = j["utm_zone"].get<int>();
  found = true;
  return p;
}

// Everything known at the ADC sample instants of one pass (motion frame unless noted).
struct PassAdc {
  std::vector<size_t> idx;   // indices into the run's ADC columns
  VectorXd u;                // s since t0
  VectorXd beta_body;        // filtered, response-time corrected, collimated (rad)
  VectorXd alpha_body;       // same, nuisance corrected (rad)
  VectorXd gauge_m, centre_y_m;
  VectorXd distance_m;       // odometer distance travelled in the pass (>= 0)
  VectorXd path_m;           // signed odometer path (chainage direction) from the run start
  VectorXd accel_x_m_s2;     // d2 path / dt2 (body x)
  VectorXd speed_m_s;        // |d path / dt|
  std::vector<uint8_t> valid_beta, valid_alpha, valid_gauge, clip;
  double sigma_beta_rad = 0;  // R of the cant observation (cant_observation_sigma)
};

// The sigma of the cant observation beta_body: filter.sigma_cant_rad when set, else the cross
// inclinometer's white noise estimated from the pass's raw readings and carried through the value
// filter and the (4.36) correction (noise gain of a + T_R / dt b), floored at
// filter.sigma_cant_floor_rad. Table 6-2's a-priori 1 mrad is 50 times the noise of the
// simulated sensor (20 urad) and, against Table 6-3's process noise, made the smoother a low pass
// that kept 17 % of a 5 m cant wave (tools/bench/track_response).
double cant_observation_sigma(const ProcessingConfig& cfg, const VectorXd& beta_raw_pass, const std::vector<uint8_t>& ok,
                              const filters::PolyFirSpec& val, const filters::PolyFirSpec& d1, double dt,
                              double response_time_s) {
  if (cfg.filter.noise.beta_rad > 0) return cfg.filter.noise.beta_rad;
  const double raw = filters::white_noise_sigma(beta_raw_pass, ok, val);
  const double gain = filters::combined_noise_gain(filters::poly_fir_coefficients(val), filters::poly_fir_coefficients(d1),
                                                   response_time_s / dt);
  const double s = raw * std::sqrt(gain);
  return std::isfinite(s) ? std::max(s, cfg.sigma_cant_floor_rad) : cfg.sigma_cant_floor_rad;
}

}  // namespace

const std::vector<std::string>& epoch_columns() {
  static const std::vector<std::string> cols = {
      "t_gps_s", "chainage_m", "E_m", "N_m", "H_m", "azimuth_rad", "curvature_per_m", "cant_mm",
      "twist_mm_per_m", "gauge_mm", "gradient_mrad", "speed_m_s", "odometer_scale", "gradient_offset_mrad"};
  return cols;
}

bool process_run(const RawRun& run, const calibration::Calibration& cal, const ProcessingConfig& cfg,
                 const TimeMap& time, ProcessResult& out, std::string& error,
                 const std::function<void(double, const char*)>& progress) {
  auto report = [&](double f, const char* s) {
    if (progress) progress(f, s);
  };
  // ---- inputs present? ------------------------------------------------------------------------
  if (!run.adc || run.adc->t_host.empty()) return error = "the run has no ADC frames (inclinometers, gauge levers)", false;
  if (!run.odometer || run.odometer->t_host.size() < 4) return error = "the run has no odometer samples", false;
  const auto& adc = *run.adc;
  const int nch = static_cast<int>(adc.volts.size());
  struct Need { const char* what; int ch; };
  for (const Need& n : {Need{"adc.reference_channel", cal.reference_channel}, Need{"adc.ground_channel", cal.ground_channel},
                        Need{"inclinometer.cross.channel", cal.cross.curve.channel}, Need{"inclinometer.long.channel", cal.longitudinal.curve.channel},
                        Need{"gauge_lever.left.channel", cal.lever_left.curve.channel}, Need{"gauge_lever.right.channel", cal.lever_right.curve.channel},
                        Need{"pt100.ambient.channel", cal.pt100_ambient.channel}}) {
    if (n.ch >= nch)
      return error = std::string("missing channel: calibration ") + n.what + " = " + std::to_string(n.ch) +
                     " but the run's ADC frames have " + std::to_string(nch) + " channels",
             false;
  }

  // ---- re-time ADC and odometer ---------------------------------------------------------------
  report(0.0, "re-time");
  std::vector<GpsTime> t_adc;
  std::vector<size_t> adc_rows;
  Duration worst_sigma;
  for (size_t i = 0; i < adc.t_host.size(); ++i) {
    Duration s;
    if (auto g = time.to_gps(adc.t_host[i], &s)) {
      t_adc.push_back(*g);
      adc_rows.push_back(i);
      worst_sigma = std::max(worst_sigma, s);
    }
  }
  const auto& odo = *run.odometer;
  std::vector<GpsTime> t_odo;
  std::vector<size_t> odo_rows;
  for (size_t i = 0; i < odo.t_host.size(); ++i)
    if (auto g = time.to_gps(odo.t_host[i])) t_odo.push_back(*g), odo_rows.push_back(i);
  if (t_adc.size() < 10 || t_odo.size() < 4) return error = "no ADC/odometer records inside the timed span of the run", false;
  const GpsTime t0 = GpsTime::from_ns(t_adc.front().ns() / 1000000000 * 1000000000);
  const VectorXd u_adc_all = filters::seconds_since(t_adc, t0);
  const VectorXd u_odo = filters::seconds_since(t_odo, t0);

  // ---- reconstruct (4.1)-(4.2), collimation (4.5), gauge (4.43)-(4.53) ------------------------
  report(0.1, "reconstruct");
  const Eigen::Index na = static_cast<Eigen::Index>(adc_rows.size());
  auto column = [&](int ch) {
    VectorXd v(na);
    for (Eigen::Index i = 0; i < na; ++i) v[i] = adc.volts[static_cast<size_t>(ch)][adc_rows[static_cast<size_t>(i)]];
    return v;
  };
  // Whole-run columns are large (a 3 h run: 0.5 M samples, 4 MB each): the raw voltages, the
  // lever and PT100 readings and the MAD windows' medians live only in the blocks that need them.
  VectorXd beta_raw, alpha_raw;
  models::GaugeColumns gauge;
  {
    const VectorXd u_ref = column(cal.reference_channel), u_gnd = column(cal.ground_channel);
    auto recon = [&](const calibration::Characteristic& c) {
      return filters::reconstruct(column(c.channel), u_gnd, u_ref, filters::LinearCharacteristic{c.gain, c.offset});
    };
    beta_raw = recon(cal.cross.curve), alpha_raw = recon(cal.longitudinal.curve);
    const VectorXd zeta_l = recon(cal.lever_left.curve), zeta_r = recon(cal.lever_right.curve);
    models::collimate(alpha_raw, beta_raw, models::Collimation{cal.delta_rad, cal.epsilon_rad});
    models::GaugeGeometry gg;
    gg.base_m = cal.gauge_base_m;
    gg.lever_left_m = cal.lever_left.lever_length_m;
    gg.lever_right_m = cal.lever_right.lever_length_m;
    gg.nominal_gauge_m = cal.gauge_nominal_mm * 1e-3;
    gg.calibration_temperature_c = cal.calibration_temperature_c;
    gg.dilatation_per_c = cal.dilatation_per_c;
    // Temperature changes slowly; a blunder in the PT100 must not reach the gauge: median-filter it.
    const VectorXd temp_f = filters::mad_label(recon(cal.pt100_ambient), cfg.mad).substituted;
    gauge = models::gauge_from_levers(zeta_l, zeta_r, temp_f, gg, cfg.reference_rail);
  }

  // ---- blunders (5.2)-(5.4) -------------------------------------------------------------------
  report(0.2, "blunders");
  // Labels as masks (1 = good) and counts; the MAD results themselves are not kept.
  auto mask = [&](const VectorXd& x, size_t& blunders) {
    const auto r = filters::mad_label(x, cfg.mad);
    std::vector<uint8_t> m(r.label.size());
    for (size_t i = 0; i < m.size(); ++i) m[i] = r.good(i) ? 1 : 0;
    blunders = r.blunders;
    return m;
  };
  size_t blunders_beta = 0, blunders_alpha = 0, blunders_gauge = 0;
  const auto ok_beta = mask(beta_raw, blunders_beta), ok_alpha = mask(alpha_raw, blunders_alpha),
             ok_gauge = mask(gauge.gauge_m, blunders_gauge);

  // ---- odometer path (4.55) and passes (5.3.2) -------------------------------------------------
  const Eigen::Index no = static_cast<Eigen::Index>(odo_rows.size());
  VectorXd net_l(no), net_r(no);
  for (Eigen::Index i = 0; i < no; ++i) {
    net_l[i] = static_cast<double>(odo.left[odo_rows[static_cast<size_t>(i)]].net());
    net_r[i] = static_cast<double>(odo.right[odo_rows[static_cast<size_t>(i)]].net());
  }
  const auto path = models::odometer_path(net_l, net_r,
                                          models::OdometerGeometry{static_cast<double>(cal.counts_per_rev),
                                                                   cal.wheel_radius_left_m, cal.wheel_radius_right_m});
  const auto passes = models::split_passes(path.centre_m, cfg.passes);
  if (passes.empty()) return error = "the trolley never moved more than passes.min_pass_m: no pass to process", false;
  // Derivatives of the odometer path in time by local cubics. The window must pass the operator's
  // pushing rhythm (about 1 Hz, +-0.05 m/s: +-0.3 m/s^2, i.e. +-30 mrad on the long inclinometer
  // through (4.31)): a cubic over +-0.1 s keeps > 98 % of a 1 Hz acceleration, whereas one over a
  // full period (+-0.5 s) keeps about a third, leaving ~14 mrad RMS in the gradient readings that
  // the gate then clips one-sidedly (a biased alpha0 in each filter direction). The counts'
  // resolution (2 pi r / counts_per_rev = 0.05 mm) adds < 0.01 m/s^2 at that width. At least 5
  // samples (cubic + 1 redundant) are kept in the window at any odometer rate.
  const double odo_step_s = median_step(u_odo);
  const double odo_half_window_s =
      std::max(0.1, 2.2 * (std::isfinite(odo_step_s) ? odo_step_s : 0.05));
  const VectorXd odo_speed = filters::local_poly_filter(u_odo, path.centre_m, odo_half_window_s, 3, filters::Derivative::First);
  const VectorXd odo_accel = filters::local_poly_filter(u_odo, path.centre_m, odo_half_window_s, 3, filters::Derivative::Second);

  // ---- GPS: grid coordinates and weights ------------------------------------------------------
  bool from_run = false;
  models::ProjectionSpec pspec = cfg.projection;
  if (cfg.projection_from_run) pspec = projection_from_manifest(run.manifest, cfg.projection, from_run);
  std::unique_ptr<models::GridProjection> proj;
  try {
    proj = std::make_unique<models::GridProjection>(pspec);
  } catch (const std::exception& e) {
    return error = std::string("gps.projection: ") + e.what(), false;
  }
  // Orthometric heights (5.3.2): the receiver's, h - N(lat, lon) from a geoid grid, or h with
  // N(chainage) from control points subtracted per pass below (chainage needs the odometer).
  using GeoidSource = GeoidSpec::Source;
  std::unique_ptr<models::GeoidGrid> geoid_grid;
  if (cfg.geoid.source == GeoidSource::Grid) {
    try {
      geoid_grid = std::make_unique<models::GeoidGrid>(cfg.geoid.grid_file);
    } catch (const std::exception& e) {
      return error = std::string("gps.geoid.grid_file: ") + e.what(), false;
    }
  }
  const models::GeoidAlongTrack geoid_points(cfg.geoid.control_points);
  size_t geoid_missing_h = 0, geoid_outside = 0;
  struct GpsObs {
    GpsTime t;
    double u;
    Eigen::Vector3d sensor;  // E, N, H of the antenna (H ellipsoidal until the pass applies N(chainage))
    models::GpsSigma sigma;
    int quality;
  };
  std::vector<GpsObs> gps;
  std::map<std::string, uint64_t> quality_classes;
  for (const auto& e : run.gnss) {
    models::GpsSolution sol = models::solution_from_gga_quality(e.quality);
    Eigen::Vector3d p(kNaN, kNaN, kNaN);
    double H = std::isfinite(e.alt_msl_m) ? e.alt_msl_m : e.h_ellipsoid_m;
    if (cfg.geoid.source != GeoidSource::Receiver) {
      H = e.h_ellipsoid_m;
      if (!std::isfinite(H)) ++geoid_missing_h;  // no geoid separation / EHT from this receiver
      else if (geoid_grid) H -= geoid_grid->undulation_m(e.lat_deg, e.lon_deg);
    }
    if (cfg.use_pjk_grid && std::isfinite(e.grid_east_m)) {
      p = {e.grid_east_m, e.grid_north_m, H};
    } else if (std::isfinite(e.lat_deg) && std::isfinite(H)) {
      p = proj->forward(e.lat_deg, e.lon_deg, H);
    }
    const char* cls = sol == models::GpsSolution::Fixed ? "rtk_fixed" : sol == models::GpsSolution::Float ? "rtk_float"
                      : sol == models::GpsSolution::Dgps ? "dgps" : sol == models::GpsSolution::Single ? "single" : "invalid";
    quality_classes[cls]++;
    const auto s = models::gps_sigma(sol, e.hdop, cfg.gps_weights);
    if (!s.usable || !p.allFinite()) continue;
    gps.push_back({e.epoch, (e.epoch - t0).seconds(), p, s, e.quality});
  }
  if (gps.empty()) return error = "no usable GPS fix in the run (configuration P needs GPS)", false;

  // ---- per pass ----------------------------------------------------------------------------------
  const auto& cols = epoch_columns();
  for (const auto& c : cols) out.epochs.add(c), out.forward.add(c);
  for (const auto& c : cols)
    if (c != "t_gps_s" && c != "twist_mm_per_m") out.epochs.add("sigma_" + c), out.forward.add("sigma_" + c);
  out.epochs.add("sigma_twist_mm_per_m");
  out.forward.add("sigma_twist_mm_per_m");
  for (auto* t : {&out.epochs, &out.forward}) t->add("pass"), t->add("gps_gap_s"), t->add("bridged");
  for (const char* c : {"t_gps_s", "pass", "cant_mm", "gauge_mm", "gradient_mrad"}) out.raw_adc.add(c);
  for (const char* c : {"t_gps_s", "pass", "E_m", "N_m", "H_m", "quality"}) out.raw_gps.add(c);

  nlohmann::json pass_summary = nlohmann::json::array();
  estimation::FilterStats total_stats;
  size_t gps_used_total = 0;
  size_t wrong_fix_total = 0;
  std::vector<std::string> sync_methods;  // per pass: which case of 5.3.4 applied
  std::vector<double> cant_sigma_rad;       // per pass: the cant observation sigma used (rad)
  // Residual statistics over all passes: count, mean, RMS per quantity.
  struct ResidualStats {
    std::map<std::string, std::array<double, 3>> acc;  // n, sum, sum of squares
    void add(const std::string& k, double v) {
      if (!std::isfinite(v)) return;
      auto& a = acc[k];
      a[0] += 1, a[1] += v, a[2] += v * v;
    }
    nlohmann::json json() const {
      nlohmann::json j = nlohmann::json::object();
      for (const auto& [k, a] : acc)
        j[k] = {{"count", static_cast<uint64_t>(a[0])}, {"mean", a[1] / a[0]}, {"rms", std::sqrt(a[2] / a[0])}};
      return j;
    }
  } resid;
  nlohmann::json wrong_fix_stretches = nlohmann::json::array();
  const double base_mm = cal.cant_base_mm;
  int pass_no = 0;
  for (const auto& pass : passes) {
    ++pass_no;
    report(0.3 + 0.6 * static_cast<double>(pass_no - 1) / static_cast<double>(passes.size()), "filter");
    const double dir = pass.direction == models::RunDirection::Against ? -1.0 : 1.0;
    // The filter runs while the trolley moves: standing still before the start and after the
    // end of a pass observes nothing about azimuth and curvature, and the model (5.44)-(5.57)
    // of uniform motion is wrong there. 1 s of standstill is kept on each side.
    size_t mv_first = pass.first, mv_last = pass.last;
    while (mv_first < pass.last && std::abs(path.centre_m[static_cast<Eigen::Index>(mv_first)] - pass.start_m) < 0.02) ++mv_first;
    while (mv_last > mv_first && std::abs(path.centre_m[static_cast<Eigen::Index>(mv_last)] - pass.end_m) < 0.02) --mv_last;
    const double ua = std::max(u_odo[static_cast<Eigen::Index>(pass.first)], u_odo[static_cast<Eigen::Index>(mv_first)] - 1.0);
    const double ub = std::min(u_odo[static_cast<Eigen::Index>(pass.last)], u_odo[static_cast<Eigen::Index>(mv_last)] + 1.0);
    PassAdc A;
    for (Eigen::Index i = 0; i < na; ++i)
      if (u_adc_all[i] >= ua && u_adc_all[i] <= ub) A.idx.push_back(static_cast<size_t>(i));
    if (A.idx.size() < 20) continue;
    const Eigen::Index n = static_cast<Eigen::Index>(A.idx.size());
    auto take = [&](const VectorXd& v) {
      VectorXd r(n);
      for (Eigen::Index i = 0; i < n; ++i) r[i] = v[static_cast<Eigen::Index>(A.idx[static_cast<size_t>(i)])];
      return r;
    };
    auto take_mask = [&](const std::vector<uint8_t>& m) {
      std::vector<uint8_t> r(static_cast<size_t>(n));
      for (Eigen::Index i = 0; i < n; ++i) r[static_cast<size_t>(i)] = m[A.idx[static_cast<size_t>(i)]];
      return r;
    };
    A.u = take(u_adc_all);
    A.valid_beta = take_mask(ok_beta);
    A.valid_alpha = take_mask(ok_alpha);
    A.valid_gauge = take_mask(ok_gauge);
    const double dt = median_step(A.u);
    const filters::PolyFirSpec val{cfg.prefilter_half_width, cfg.prefilter_order, filters::Derivative::Value};
    // The rate for (4.36) over +-rate_half_window_s (at least the value filter's window): T_R
    // multiplies the derivative's noise (the 5-point cubic's 0.95 / dt gain (5.15) makes 14 x the
    // sample noise at 50 Hz with T_R = 0.3 s), while the signal to be undelayed lives below a few Hz.
    const double rate_w = cfg.rate_half_window_s;
    const int rate_m = std::max(cfg.prefilter_half_width, static_cast<int>(std::lround(rate_w / dt)));
    const filters::PolyFirSpec d1{rate_m, cfg.prefilter_order, filters::Derivative::First};
    // (5.5)-(5.16) low pass with derivative, then (4.36) response time (intermediates scoped).
    auto undelay = [&](const VectorXd& raw, const std::vector<uint8_t>& ok, double response_time_s) {
      const VectorXd p = take(raw);
      return models::response_time_correct(filters::poly_fir_apply(p, dt, val, filters::EdgeMode::Shift, ok),
                                           filters::poly_fir_apply(p, dt, d1, filters::EdgeMode::Shift, ok),
                                           response_time_s);
    };
    VectorXd beta_u = undelay(beta_raw, A.valid_beta, cal.cross.response_time_s);
    A.sigma_beta_rad = cant_observation_sigma(cfg, take(beta_raw), A.valid_beta, val, d1, dt, cal.cross.response_time_s);
    VectorXd alpha_u = undelay(alpha_raw, A.valid_alpha, cal.longitudinal.response_time_s);
    A.gauge_m = filters::poly_fir_apply(take(gauge.gauge_m), dt, val, filters::EdgeMode::Shift, A.valid_gauge);
    A.centre_y_m = filters::poly_fir_apply(take(gauge.centre_y_m), dt, val, filters::EdgeMode::Shift, A.valid_gauge);
    // Odometer at the ADC instants (5.3.4, local cubic polynomials).
    filters::SyncPolyParams sp;
    sp.max_gap_s = cfg.sync_max_gap_s;
    A.path_m = filters::sync_local_poly(u_odo, path.centre_m, A.u, sp);
    // Plan curvature from the two measuring wheels (4.55 keeps both): in a curve the outer wheel
    // rolls farther, d(l_left - l_right) / dl = kappa * b with b the distance of the wheels'
    // contact points (at the running edges: the gauge, measured by the levers). Slope of a local
    // line over +-2 m of path: the counts' 0.05 mm resolution gives < 2e-5 /m.
    VectorXd kappa_odo = VectorXd::Constant(n, kNaN);
    const Eigen::Index stride = std::max<Eigen::Index>(1, static_cast<Eigen::Index>(std::lround(0.2 / dt)));
    {
      const VectorXd lr = filters::sync_local_poly(u_odo, VectorXd(path.left_m - path.right_m), A.u, sp);
      VectorXd ab = dir * A.path_m;
      for (Eigen::Index i = 1; i < n; ++i)
        if (std::isfinite(ab[i - 1])) ab[i] = std::max(ab[i], ab[i - 1]);
      const VectorXd slope = local_poly_strided(ab, lr, 2.0, 1, filters::Derivative::First, stride);
      double gsum = 0;
      Eigen::Index gn = 0;
      for (Eigen::Index i = 0; i < n; ++i)
        if (A.valid_gauge[static_cast<size_t>(i)] && std::isfinite(A.gauge_m[i])) gsum += A.gauge_m[i], ++gn;
      const double b = gn > 0 ? gsum / static_cast<double>(gn) : cal.gauge_nominal_mm * 1e-3;
      kappa_odo = dir * slope / b;
    }
    A.accel_x_m_s2 = filters::sync_local_poly(u_odo, odo_accel, A.u, sp);
    A.speed_m_s = filters::sync_local_poly(u_odo, odo_speed, A.u, sp).cwiseAbs();
    A.distance_m = (A.path_m.array() - pass.start_m) * dir;
    // (4.31): a forward acceleration pretends a climb in the body-x reading.
    A.alpha_body = cfg.correct_translatory ? models::nuisance_correct(alpha_u, A.accel_x_m_s2) : alpha_u;
    A.beta_body = beta_u;
    A.clip = models::clip_borders(path.centre_m, pass, cfg.clip_m);
    // clip_borders is per odometer sample: carry it to ADC samples by the nearest odometer sample.
    std::vector<uint8_t> clip_adc(static_cast<size_t>(n), 1);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d = A.distance_m[i];
      const double len = std::abs(pass.end_m - pass.start_m);
      clip_adc[static_cast<size_t>(i)] = (std::isfinite(d) && d >= cfg.clip_m && d <= len - cfg.clip_m) ? 1 : 0;
    }

    // GPS epochs of this pass.
    std::vector<size_t> gsel;
    for (size_t k = 0; k < gps.size(); ++k)
      if (gps[k].u >= A.u[0] && gps[k].u <= A.u[n - 1]) gsel.push_back(k);
    const Eigen::Index ng = static_cast<Eigen::Index>(gsel.size());
    VectorXd u_g(ng);
    for (Eigen::Index k = 0; k < ng; ++k) u_g[k] = gps[gsel[static_cast<size_t>(k)]].u;
    // Antenna heights of this pass; with control points, h - N at the odometer's chainage.
    VectorXd sensor_H(ng);
    for (Eigen::Index k = 0; k < ng; ++k) sensor_H[k] = gps[gsel[static_cast<size_t>(k)]].sensor.z();
    if (cfg.geoid.source == GeoidSource::ControlPoints) {
      const VectorXd chain_g = filters::sync_local_poly(A.u, A.path_m, u_g, sp);
      for (Eigen::Index k = 0; k < ng; ++k) {
        if (!std::isfinite(chain_g[k])) {
          sensor_H[k] = kNaN;  // no chainage, no undulation: the fix is not used
          continue;
        }
        geoid_outside += geoid_points.inside(chain_g[k]) ? 0 : 1;
        sensor_H[k] -= geoid_points.undulation_m(chain_g[k]);
      }
    }

    // Epoch list: ADC epochs and GPS epochs merged by time. Kept identical across iterations so
    // that a smoothed solution can serve as the next linearisation reference.
    struct Slot { double u; bool is_gps; Eigen::Index k; };
    std::vector<Slot> slots;
    slots.reserve(static_cast<size_t>(n + ng));
    for (Eigen::Index i = 0; i < n; ++i) slots.push_back({A.u[i], false, i});
    for (Eigen::Index k = 0; k < ng; ++k) slots.push_back({u_g[k], true, k});
    std::stable_sort(slots.begin(), slots.end(), [](const Slot& a, const Slot& b) { return a.u < b.u; });

    std::vector<estimation::EpochObservations> obs(slots.size());
    estimation::SmootherResult res;
    std::vector<StateVector> reference;
    VectorXd kappa_adc = VectorXd::Zero(n);   // track curvature at ADC epochs (iteration > 1)
    // Wheel curvature with its bias removed, where it agrees with the GPS one: an observation of
    // kappa in the next iteration (models.odometer_curvature_observation), NaN elsewhere.
    VectorXd kappa_obs = VectorXd::Constant(n, kNaN);
    VectorXd tau_gps(ng);                     // azimuth of motion at GPS epochs
    {
      // First azimuth from the GPS trajectory itself (5.20).
      std::vector<double> ug(gsel.size()), e(gsel.size()), nn(gsel.size());
      for (size_t k = 0; k < gsel.size(); ++k) ug[k] = gps[gsel[k]].u, e[k] = gps[gsel[k]].sensor.x(), nn[k] = gps[gsel[k]].sensor.y();
      const VectorXd U = to_vec(ug);
      const VectorXd dE = filters::local_poly_filter(U, to_vec(e), 3.0, 2, filters::Derivative::First);
      const VectorXd dN = filters::local_poly_filter(U, to_vec(nn), 3.0, 2, filters::Derivative::First);
      for (Eigen::Index k = 0; k < ng; ++k) tau_gps[k] = models::azimuth_from_rates(dE[k], dN[k]);
    }
    VectorXd beta_obs(n), gps_E(ng), gps_N(ng), gps_H(ng);
    VectorXd raw_E, raw_N, raw_H;  // first iteration: independent of any filter result
    // Suspected wrong fixes (estimation/wrong_fix.hpp), per GPS epoch of the pass: found in the
    // last iteration (which has the wheels' curvature) and excluded from its final smoothing, so
    // the products never rest on a solution that was pulled towards a wrong fix.
    std::vector<uint8_t> wrong_fix(static_cast<size_t>(ng), 0);
    std::vector<size_t> gps_slot(static_cast<size_t>(ng), 0);
    for (size_t s = 0; s < slots.size(); ++s)
      if (slots[s].is_gps) gps_slot[static_cast<size_t>(slots[s].k)] = s;
    const int n_iter = std::max(1, cfg.iterations);
    filters::SyncConvolveParams sc;
    // The channels are pre-filtered already: m = 1, p = 2 is the quadratic through three samples,
    // i.e. the coinciding sample itself.
    sc.filter = {1, 2, filters::Derivative::Value};
    const bool pps_grid = filters::samples_on_epoch_grid(A.u, u_g, sc.match_tolerance_s);
    sync_methods.push_back(pps_grid ? "convolution (5.18): ADC on the PPS grid" : "local cubic polynomials (5.3.4)");
    cant_sigma_rad.push_back(A.sigma_beta_rad);
    for (int iter = 0; iter < n_iter; ++iter) {
      // The previous solution lives on in `reference`, kappa_adc and tau_gps: free its columns
      // before the next smoothing allocates its own (the peak memory of a long run).
      res = {};
      // Cant reading without the centripetal acceleration of the previous solution's curvature.
      for (Eigen::Index i = 0; i < n; ++i) {
        const double ay = models::centripetal_left_m_s2(A.speed_m_s[i], kappa_adc[i]);
        beta_obs[i] = (cfg.correct_centripetal && iter > 0) ? A.beta_body[i] - ay / models::kGravity_m_s2 : A.beta_body[i];
      }
      // Attitude and centre-line offset at the GPS epochs (5.3.4), reduction (5.19).
      // PPS-triggered ADC: the channels, already smoothed by the symmetric polynomial FIR
      // ((5.5)-(5.16), the alpha of (5.18)), are taken at the sample coinciding with each epoch;
      // otherwise cubic local polynomials interpolate between the polled samples.
      auto sync = [&](const VectorXd& y) {
        return pps_grid ? filters::sync_convolve(A.u, y, u_g, sc) : filters::sync_local_poly(A.u, y, u_g, sp);
      };
      const VectorXd roll_g = sync(beta_obs);
      const VectorXd alpha_g = sync(A.alpha_body);
      const VectorXd cy_g = sync(A.centre_y_m);
      const Eigen::Vector3d antenna(cal.antenna_body_m[0], cal.antenna_body_m[1], cal.antenna_body_m[2]);
      for (Eigen::Index k = 0; k < ng; ++k) {
        const auto& g = gps[gsel[static_cast<size_t>(k)]];
        const auto att = models::attitude_from_inclinations(alpha_g[k], roll_g[k]);
        const double az_body = wrap_pi(tau_gps[k] + (dir < 0 ? kPi : 0.0));
        Eigen::Vector3d c(g.sensor.x(), g.sensor.y(), sensor_H[k]);
        // No height (control-point geoid without a chainage here): the whole fix is unusable.
        if (std::isfinite(att.roll_rad) && std::isfinite(att.pitch_rad) && std::isfinite(az_body) && std::isfinite(cy_g[k]) &&
            std::isfinite(c.z())) {
          c = models::reduce_to_centre_line(c, models::R_body_to_grid(att.roll_rad, att.pitch_rad, az_body),
                                            Eigen::Vector3d(0, cy_g[k], 0), antenna);
        } else {
          c.setConstant(kNaN);
        }
        gps_E[k] = c.x(), gps_N[k] = c.y(), gps_H[k] = c.z();
      }
      if (iter == 0) raw_E = gps_E, raw_N = gps_N, raw_H = gps_H;
      double next_curvature_mark_m = -kInf;  // next path distance for a wheel-curvature observation
      for (size_t s = 0; s < slots.size(); ++s) {
        auto& o = obs[s];
        o = {};
        const auto& sl = slots[s];
        o.t = t0 + Duration::from_seconds(sl.u);
        if (sl.is_gps) {
          const auto& g = gps[gsel[static_cast<size_t>(sl.k)]];
          o.t = g.t;
          if (std::isfinite(gps_E[sl.k])) {  // values always, so a re-admitted fix has them
            if (!wrong_fix[static_cast<size_t>(sl.k)]) o.mask = estimation::kObsPosition | estimation::kObsHeight;
            o.E_m = gps_E[sl.k], o.N_m = gps_N[sl.k], o.H_m = gps_H[sl.k];
            o.var_E_m2 = o.var_N_m2 = g.sigma.horizontal_m * g.sigma.horizontal_m;
            o.var_H_m2 = g.sigma.vertical_m * g.sigma.vertical_m;
          }
        } else {
          const Eigen::Index i = sl.k;
          const size_t iu = static_cast<size_t>(i);
          if (std::isfinite(A.distance_m[i])) o.mask |= estimation::kObsOdometer, o.odometer_m = A.distance_m[i];
          if (clip_adc[iu] && A.valid_beta[iu] && std::isfinite(beta_obs[i])) o.mask |= estimation::kObsCant, o.beta_rad = beta_obs[i], o.sigma_beta_rad = A.sigma_beta_rad;
          if (A.valid_gauge[iu] && std::isfinite(A.gauge_m[i])) o.mask |= estimation::kObsGauge, o.gauge_m = A.gauge_m[i];
          if (clip_adc[iu] && A.valid_alpha[iu] && std::isfinite(A.alpha_body[i]))
            o.mask |= estimation::kObsGradient, o.alpha_rad = dir * A.alpha_body[i];  // gradient of motion
          if (cfg.odometer_curvature_observation && std::isfinite(kappa_obs[i]) && std::isfinite(A.distance_m[i]) &&
              A.distance_m[i] >= next_curvature_mark_m) {
            o.mask |= estimation::kObsCurvature, o.kappa_per_m = dir * kappa_obs[i];
            next_curvature_mark_m = A.distance_m[i] + cfg.odometer_curvature_spacing_m;
          }
        }
      }
      estimation::SmootherOptions opt;
      if (!reference.empty()) opt.reference = reference;
      // Only the last smoothing's forward filter is a product (--raw); nothing reads the backward
      // filter's estimates (their memory is a quarter of a long run's peak).
      opt.keep_backward = false;
      opt.keep_forward = out.with_raw && iter + 1 == n_iter;
      opt.smoothed_sigma = iter + 1 == n_iter;  // an earlier iteration serves as reference only (x)
      estimation::SmootherOptions opt_detect = opt;  // the detection reads the smoothed x only
      opt_detect.keep_forward = false;
      opt_detect.smoothed_sigma = false;
      const bool detect = cfg.wrong_fix.enabled && iter + 1 == n_iter;
      if (!detect) {
        res = estimation::smooth(obs, cfg.filter, opt);
        if (!res.ok) return error = "pass " + std::to_string(pass_no) + ": " + res.error, false;
      }
      if (detect) {
        // Detection smoothing: the fixes at wrong_fix_deweight x their sigma, so that the wheels'
        // curvature, the odometer and the inclinations shape the track and a wrong fix shows in
        // the residuals at nearly its full size (at full weight the smoother is pulled half way
        // and the test can end up flagging the good fixes next to it). wrong_fix_rounds > 1
        // repeats it without the previous round's suspects until they no longer change.
        const double f2 = cfg.wrong_fix_deweight * cfg.wrong_fix_deweight;
        std::fill(wrong_fix.begin(), wrong_fix.end(), uint8_t{0});
        auto set_gps_masks = [&]() {
          for (Eigen::Index k = 0; k < ng; ++k) {
            auto& o = obs[gps_slot[static_cast<size_t>(k)]];
            const bool use = std::isfinite(gps_E[k]) && !wrong_fix[static_cast<size_t>(k)];
            o.mask = use ? static_cast<uint8_t>(estimation::kObsPosition | estimation::kObsHeight) : uint8_t{0};
          }
        };
        std::vector<std::array<double, 3>> var(static_cast<size_t>(ng));
        for (Eigen::Index k = 0; k < ng; ++k) {
          auto& o = obs[gps_slot[static_cast<size_t>(k)]];
          var[static_cast<size_t>(k)] = {o.var_E_m2, o.var_N_m2, o.var_H_m2};
          o.var_E_m2 *= f2, o.var_N_m2 *= f2, o.var_H_m2 *= f2;
        }
        for (int round = 0; round < cfg.wrong_fix_rounds; ++round) {
          set_gps_masks();
          const auto det = estimation::smooth(obs, cfg.filter, opt_detect);
          if (!det.ok) return error = "pass " + std::to_string(pass_no) + ": " + det.error, false;
          std::vector<estimation::GpsResidual> rr(static_cast<size_t>(ng));
          for (Eigen::Index k = 0; k < ng; ++k) {
            const size_t ku = static_cast<size_t>(k);
            const auto c = static_cast<Eigen::Index>(gps_slot[ku]);
            const auto& g = gps[gsel[ku]];
            auto& e = rr[ku];
            e.t_s = u_g[k];
            e.valid = std::isfinite(gps_E[k]);
            e.dE_m = gps_E[k] - det.smoothed.x(estimation::kEasting, c);
            e.dN_m = gps_N[k] - det.smoothed.x(estimation::kNorthing, c);
            e.dH_m = gps_H[k] - det.smoothed.x(estimation::kHeight, c);
            e.sigma_h_m = g.sigma.horizontal_m, e.sigma_v_m = g.sigma.vertical_m;
            e.azimuth_rad = det.smoothed.x(estimation::kAzimuth, c);
          }
          auto w = estimation::detect_wrong_fixes(rr, cfg.wrong_fix);
          const bool same = w.suspect == wrong_fix;
          wrong_fix = std::move(w.suspect);
          if (same) break;
        }
        for (Eigen::Index k = 0; k < ng; ++k) {
          auto& o = obs[gps_slot[static_cast<size_t>(k)]];
          const auto& v = var[static_cast<size_t>(k)];
          o.var_E_m2 = v[0], o.var_N_m2 = v[1], o.var_H_m2 = v[2];
        }
        set_gps_masks();
        res = estimation::smooth(obs, cfg.filter, opt);  // the final one, at full weight
        if (!res.ok) return error = "pass " + std::to_string(pass_no) + ": " + res.error, false;
      }
      if (iter + 1 == n_iter) break;  // what follows only prepares a next iteration
      // Next iteration: curvature at ADC epochs, azimuth at GPS epochs, relinearise.
      reference.resize(slots.size());
      for (size_t s = 0; s < slots.size(); ++s) {
        reference[s] = res.smoothed.x.col(static_cast<Eigen::Index>(s));
        const auto& sl = slots[s];
        if (sl.is_gps) tau_gps[sl.k] = res.smoothed.x(estimation::kAzimuth, static_cast<Eigen::Index>(s));
        else kappa_adc[sl.k] = dir * res.smoothed.x(estimation::kCurvature, static_cast<Eigen::Index>(s));
      }
      // The centripetal term v^2 kappa / g (1.15 mm of cant at 1.5 m/s on R = 300 m) takes the
      // curvature from the smoothed plan. From 1 Hz RTK alone that curvature is wrong by 2e-4 to
      // 9e-4 /m over stretches of 10 s (the GPS errors' Gauss-Markov part, wrong fixes), which
      // reaches the cant almost in full (0.34 mm per 1e-3 /m at 1.5 m/s) and, on a cant ramp laid
      // over a clothoid, shows up as an apparent lag. A local quadratic over
      // +-curvature_half_window_m of chainage averages it; the designed curvature (piecewise
      // linear in chainage) passes, rounded at element junctions by about 0.12 x (rate change)
      // x half window: 1.3e-4 /m (0.05 mm of cant) for a 60 m clothoid to R = 300 m at 20 m.
      const double kw = cfg.curvature_half_window_m;
      if (kw > 0) {
        VectorXd ch(n);
        for (size_t s = 0; s < slots.size(); ++s)
          if (!slots[s].is_gps) ch[slots[s].k] = res.smoothed.x(estimation::kChainage, static_cast<Eigen::Index>(s));
        for (Eigen::Index i = 1; i < n; ++i) ch[i] = std::max(ch[i], ch[i - 1]);  // non-decreasing abscissa
        const VectorXd ks = local_poly_strided(ch, kappa_adc, kw, 2, filters::Derivative::Value, stride);
        for (Eigen::Index i = 0; i < n; ++i)
          if (std::isfinite(ks[i])) kappa_adc[i] = ks[i];
        if (cfg.odometer_curvature) {
          // Better still, the two wheels' curvature (exact in shape, no GPS noise) with its slowly
          // varying bias (wheel dirt: a relative radius change eps reads as eps / b) taken from
          // the GPS curvature as a running median over +-odometer_curvature_bias_window_m (a
          // median: a wrong fix or a float stretch bends the GPS curvature by 3e-4 /m for tens of
          // metres). That serves the centripetal term of the next iteration and the slip test:
          // where the two disagree by more than 2e-3 /m (0.1 m slip on one wheel makes 0.03 /m
          // over the 2 m slope window) the GPS one is kept and the wheels are not observed. The
          // observation itself is the raw wheel curvature: the filter estimates its bias as a
          // state (estimation::kCurvatureBias), which cannot take up a wrong fix.
          const double bw = cfg.odometer_curvature_bias_window_m;
          const VectorXd diff = kappa_adc - kappa_odo;
          const VectorXd bias = running_median(ch, diff, bw);
          for (Eigen::Index i = 0; i < n; ++i) {
            const double k = kappa_odo[i] + bias[i];
            const bool agree = std::isfinite(k) && std::abs(k - kappa_adc[i]) < 2e-3;
            kappa_obs[i] = agree ? kappa_odo[i] : kNaN;
            if (agree) kappa_adc[i] = k;
          }
        }
      }
    }

    // ---- residuals of the observations against the final smoothed solution ----------------------
    // GPS split into along / across the smoothed azimuth; the filter's own innovations are in the
    // forward/backward statistics. Only observations the forward filter used are counted.
    for (size_t s = 0; s < slots.size(); ++s) {
      const auto& o = obs[s];
      const auto c = static_cast<Eigen::Index>(s);
      const auto x = [&](int st) { return res.smoothed.x(st, c); };
      const uint8_t used = res.forward_used[s];
      // mm figures of RTK fixed solutions only (a float fix's decimetres would swamp them).
      const bool fixed = slots[s].is_gps && models::solution_from_gga_quality(gps[gsel[static_cast<size_t>(slots[s].k)]].quality) ==
                                                 models::GpsSolution::Fixed;
      if (used & estimation::kObsPosition) {
        const double dE = o.E_m - x(estimation::kEasting), dN = o.N_m - x(estimation::kNorthing);
        const double tau = x(estimation::kAzimuth);
        if (fixed) {
          resid.add("gps_fixed_along_mm", 1e3 * (dE * std::sin(tau) + dN * std::cos(tau)));
          resid.add("gps_fixed_across_mm", 1e3 * (dE * std::cos(tau) - dN * std::sin(tau)));
        }
        // E and N both: count = 2 per fix.
        resid.add("gps_horizontal_normalised", dE / std::sqrt(o.var_E_m2));
        resid.add("gps_horizontal_normalised", dN / std::sqrt(o.var_N_m2));
      }
      if (used & estimation::kObsHeight) {
        if (fixed) resid.add("gps_fixed_height_mm", 1e3 * (o.H_m - x(estimation::kHeight)));
        resid.add("gps_height_normalised", (o.H_m - x(estimation::kHeight)) / std::sqrt(o.var_H_m2));
      }
      if (used & estimation::kObsCant) resid.add("cant_mm", base_mm * (o.beta_rad - x(estimation::kCantAngle)));
      if (used & estimation::kObsGauge) resid.add("gauge_mm", 1e3 * (o.gauge_m - x(estimation::kGauge)));
      if (used & estimation::kObsGradient)
        resid.add("gradient_mrad", 1e3 * (o.alpha_rad - (x(estimation::kGradient) - x(estimation::kGradientOffset))));
    }

    // ---- products of this pass -------------------------------------------------------------------
    auto emit = [&](products::Table& T, const estimation::Estimates& est) {
      const size_t first_row = T.rows();
      // Column references looked up once (the table is addressed by name).
      auto& c_t_gps_s = T.col("t_gps_s");
      auto& c_chainage_m = T.col("chainage_m");
      auto& c_E_m = T.col("E_m");
      auto& c_N_m = T.col("N_m");
      auto& c_H_m = T.col("H_m");
      auto& c_azimuth_rad = T.col("azimuth_rad");
      auto& c_curvature_per_m = T.col("curvature_per_m");
      auto& c_cant_mm = T.col("cant_mm");
      auto& c_twist_mm_per_m = T.col("twist_mm_per_m");
      auto& c_gauge_mm = T.col("gauge_mm");
      auto& c_gradient_mrad = T.col("gradient_mrad");
      auto& c_speed_m_s = T.col("speed_m_s");
      auto& c_odometer_scale = T.col("odometer_scale");
      auto& c_gradient_offset_mrad = T.col("gradient_offset_mrad");
      auto& c_sigma_chainage_m = T.col("sigma_chainage_m");
      auto& c_sigma_E_m = T.col("sigma_E_m");
      auto& c_sigma_N_m = T.col("sigma_N_m");
      auto& c_sigma_H_m = T.col("sigma_H_m");
      auto& c_sigma_azimuth_rad = T.col("sigma_azimuth_rad");
      auto& c_sigma_curvature_per_m = T.col("sigma_curvature_per_m");
      auto& c_sigma_cant_mm = T.col("sigma_cant_mm");
      auto& c_sigma_gauge_mm = T.col("sigma_gauge_mm");
      auto& c_sigma_gradient_mrad = T.col("sigma_gradient_mrad");
      auto& c_sigma_speed_m_s = T.col("sigma_speed_m_s");
      auto& c_sigma_odometer_scale = T.col("sigma_odometer_scale");
      auto& c_sigma_gradient_offset_mrad = T.col("sigma_gradient_offset_mrad");
      auto& c_pass = T.col("pass");
      auto& c_gps_gap_s = T.col("gps_gap_s");
      auto& c_bridged = T.col("bridged");
      auto& c_sigma_twist_mm_per_m = T.col("sigma_twist_mm_per_m");
      // Every column grows by slots.size() rows: reserved once (no doubling, no 2x capacity).
      for (size_t c = 0; c < T.columns(); ++c) T.col(T.names()[c]).reserve(first_row + slots.size());
      std::vector<double> chain, cant, cant_sig;
      chain.reserve(slots.size()), cant.reserve(slots.size()), cant_sig.reserve(slots.size());
      for (size_t s = 0; s < slots.size(); ++s) {
        const Eigen::Index c = static_cast<Eigen::Index>(s);
        auto x = [&](int st) { return est.x(st, c); };
        auto sg = [&](int st) { return est.sigma(st, c); };
        const double beta = x(estimation::kCantAngle);
        c_t_gps_s.push_back(obs[s].t.seconds());
        c_chainage_m.push_back(pass.start_m + dir * x(estimation::kChainage));
        c_E_m.push_back(x(estimation::kEasting));
        c_N_m.push_back(x(estimation::kNorthing));
        c_H_m.push_back(x(estimation::kHeight));
        c_azimuth_rad.push_back(wrap_pi(x(estimation::kAzimuth) + (dir < 0 ? kPi : 0.0)));
        c_curvature_per_m.push_back(dir * x(estimation::kCurvature));
        c_cant_mm.push_back(base_mm * std::sin(beta));
        c_twist_mm_per_m.push_back(kNaN);  // below, from cant over chainage
        c_sigma_twist_mm_per_m.push_back(kNaN);
        c_gauge_mm.push_back(1e3 * x(estimation::kGauge));
        c_gradient_mrad.push_back(1e3 * dir * x(estimation::kGradient));
        c_speed_m_s.push_back(dir * x(estimation::kSpeed));
        c_odometer_scale.push_back(x(estimation::kOdometerScale));
        c_gradient_offset_mrad.push_back(1e3 * dir * x(estimation::kGradientOffset));
        c_sigma_chainage_m.push_back(sg(estimation::kChainage));
        c_sigma_E_m.push_back(sg(estimation::kEasting));
        c_sigma_N_m.push_back(sg(estimation::kNorthing));
        c_sigma_H_m.push_back(sg(estimation::kHeight));
        c_sigma_azimuth_rad.push_back(sg(estimation::kAzimuth));
        c_sigma_curvature_per_m.push_back(sg(estimation::kCurvature));
        c_sigma_cant_mm.push_back(base_mm * std::abs(std::cos(beta)) * sg(estimation::kCantAngle));
        c_sigma_gauge_mm.push_back(1e3 * sg(estimation::kGauge));
        c_sigma_gradient_mrad.push_back(1e3 * sg(estimation::kGradient));
        c_sigma_speed_m_s.push_back(sg(estimation::kSpeed));
        c_sigma_odometer_scale.push_back(sg(estimation::kOdometerScale));
        c_sigma_gradient_offset_mrad.push_back(1e3 * sg(estimation::kGradientOffset));
        c_pass.push_back(pass_no);
        const double gap = res.position_gap_s.size() > c ? res.position_gap_s[c] : kNaN;
        c_gps_gap_s.push_back(std::isfinite(gap) ? gap : 1e9);
        // Bridged: farther than two GPS intervals (2 s at 1 Hz) from an accepted fix.
        c_bridged.push_back(gap > 2.0 ? 1.0 : 0.0);
        chain.push_back(c_chainage_m.back());
        cant.push_back(c_cant_mm.back());
        cant_sig.push_back(c_sigma_cant_mm.back());
      }
      // Twist over the base b, centred: (cant(l + b/2) - cant(l - b/2)) / b, on the pass's own
      // chainage axis (made increasing for the interpolation). Its sigma treats the two cants as
      // independent: an upper bound, since smoothed cants 3 m apart are positively correlated.
      std::vector<size_t> order(chain.size());
      std::iota(order.begin(), order.end(), size_t{0});
      std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return chain[a] < chain[b]; });
      std::vector<double> cs, cc, csig;
      for (size_t k : order) {
        if (!cs.empty() && chain[k] <= cs.back()) continue;
        cs.push_back(chain[k]);
        cc.push_back(cant[k]);
        csig.push_back(cant_sig[k]);
      }
      const double hb = 0.5 * cfg.twist_base_m;
      for (size_t s = 0; s < chain.size(); ++s) {
        const double a = interp(cs, cc, chain[s] - hb), b = interp(cs, cc, chain[s] + hb);
        const double sa = interp(cs, csig, chain[s] - hb), sb = interp(cs, csig, chain[s] + hb);
        c_twist_mm_per_m[first_row + s] = (b - a) / cfg.twist_base_m;
        c_sigma_twist_mm_per_m[first_row + s] = std::sqrt(sa * sa + sb * sb) / cfg.twist_base_m;
      }
    };
    emit(out.epochs, res.smoothed);
    if (out.with_raw) emit(out.forward, res.forward);
    for (Eigen::Index i = 0; out.with_raw && i < n; ++i) {
      out.raw_adc.col("t_gps_s").push_back((t0 + Duration::from_seconds(A.u[i])).seconds());
      out.raw_adc.col("pass").push_back(pass_no);
      const Eigen::Index r = static_cast<Eigen::Index>(A.idx[static_cast<size_t>(i)]);
      out.raw_adc.col("cant_mm").push_back(base_mm * std::sin(beta_raw[r]));
      out.raw_adc.col("gauge_mm").push_back(1e3 * gauge.gauge_m[r]);
      out.raw_adc.col("gradient_mrad").push_back(1e3 * alpha_raw[r]);
    }
    for (Eigen::Index k = 0; out.with_raw && k < ng; ++k) {
      const auto& g = gps[gsel[static_cast<size_t>(k)]];
      out.raw_gps.col("t_gps_s").push_back(g.t.seconds());
      out.raw_gps.col("pass").push_back(pass_no);
      out.raw_gps.col("E_m").push_back(raw_E[k]);
      out.raw_gps.col("N_m").push_back(raw_N[k]);
      out.raw_gps.col("H_m").push_back(raw_H[k]);
      out.raw_gps.col("quality").push_back(g.quality);
    }
    gps_used_total += static_cast<size_t>(ng);
    size_t wrong_fix_epochs = 0;
    bool in_stretch = false;  // the previous usable fix was a suspect (epochs without one do not split a stretch)
    for (size_t k = 0; k < wrong_fix.size(); ++k) {
      if (!std::isfinite(gps_E[static_cast<Eigen::Index>(k)])) continue;
      if (!wrong_fix[k]) {
        in_stretch = false;
        continue;
      }
      ++wrong_fix_epochs;
      const double t = gps[gsel[k]].t.seconds();
      if (in_stretch) {
        wrong_fix_stretches.back()["end_t_gps_s"] = t;
        wrong_fix_stretches.back()["epochs"] = wrong_fix_stretches.back()["epochs"].get<size_t>() + 1;
      } else {
        wrong_fix_stretches.push_back({{"pass", pass_no}, {"start_t_gps_s", t}, {"end_t_gps_s", t}, {"epochs", 1}});
      }
      in_stretch = true;
    }
    wrong_fix_total += wrong_fix_epochs;
    const auto& fs = res.forward_stats;
    total_stats.epochs += fs.epochs;
    for (int b = 0; b < estimation::kObservationGroups; ++b) {
      total_stats.used[b] += fs.used[b], total_stats.rejected[b] += fs.rejected[b], total_stats.forced[b] += fs.forced[b];
      total_stats.innovation[b] += fs.innovation[b];
    }
    size_t bridged = 0;
    for (Eigen::Index c = 0; c < res.position_gap_s.size(); ++c) bridged += res.position_gap_s[c] > 2.0;
    pass_summary.push_back({{"pass", pass_no}, {"direction", dir > 0 ? "along" : "against"}, {"synchronisation", sync_methods.back()}, {"cant_observation_sigma_rad", cant_sigma_rad.back()},
                            {"start_chainage_m", pass.start_m}, {"end_chainage_m", pass.end_m},
                            {"start_t_gps_s", (t0 + Duration::from_seconds(ua)).seconds()},
                            {"duration_s", ub - ua}, {"epochs", slots.size()}, {"gps_epochs", ng},
                            {"bridged_epochs", bridged}, {"gps_wrong_fix_epochs", wrong_fix_epochs},
                            {"smoother_fallback_epochs", res.combination_failures}});
    if (fs.used[estimation::group_index(estimation::kObsCurvature)] > 0) {
      // The wheels' curvature bias as the smoother saw it, in the
      // direction of motion: a radius calibration error shows as its mean (1e-4 /m is about
      // 1.4e-4 in the radius ratio), wheel dirt as its spread. Not a product, a health figure.
      double lo = kInf, hi = -kInf, sum = 0;
      const Eigen::Index ne = res.smoothed.x.cols();
      for (Eigen::Index c = 0; c < ne; ++c) {
        const double b = res.smoothed.x(estimation::kCurvatureBias, c);
        lo = std::min(lo, b), hi = std::max(hi, b), sum += b;
      }
      pass_summary.back()["wheel_curvature_bias_per_m"] = {
          {"mean", ne ? sum / static_cast<double>(ne) : kNaN}, {"min", lo}, {"max", hi}};
    }
  }
  if (out.epochs.rows() == 0) return error = "no pass had enough ADC samples to be processed", false;

  report(0.9, "products");
  out.track = products::resample(out.epochs, "chainage_m", cfg.resample_step_m, "pass", {"bridged"});
  const char* group_names[estimation::kObservationGroups] = {"position", "height", "odometer", "cant",
                                                              "gauge", "gradient", "curvature"};
  nlohmann::json rejected, used, innovations = nlohmann::json::object();
  for (int b = 0; b < estimation::kObservationGroups; ++b) {
    rejected[group_names[b]] = total_stats.rejected[b];
    used[group_names[b]] = total_stats.used[b];
    const auto& in = total_stats.innovation[b];
    if (in.count == 0) continue;
    // Forward filter, accepted observations: normalised innovation nu / sqrt(S) (position block:
    // d2 per degree of freedom); rms near 1 = the noise model fits (absolute_model.hpp).
    innovations[group_names[b]] = {{"count", in.count}, {"rms", in.rms()}};
    if (b != 0) innovations[group_names[b]]["mean_z"] = in.mean_z();  // the position block has d2 only
  }
  out.summary["innovations_forward"] = innovations;
  out.summary["software_version"] = kVersion;
  out.summary["epochs"] = out.epochs.rows();
  out.summary["track_rows"] = out.track.rows();
  out.summary["passes"] = pass_summary;
  out.summary["adc_frames"] = adc.t_host.size();
  out.summary["adc_frames_timed"] = t_adc.size();
  out.summary["odometer_samples"] = odo.t_host.size();
  out.summary["gps_epochs"] = run.gnss.size();
  out.summary["gps_epochs_used"] = gps_used_total;
  // Observation minus smoothed solution (units in the names; *_normalised: divided by the
  // observation's sigma, so an RMS near or below 1 means the weights fit the data).
  out.summary["residuals_smoothed"] = resid.json();
  {
    const char* src = cfg.geoid.source == GeoidSource::Grid ? "grid"
                      : cfg.geoid.source == GeoidSource::ControlPoints ? "control_points" : "receiver";
    nlohmann::json gj = {{"source", src}, {"epochs_without_ellipsoidal_height", geoid_missing_h}};
    if (geoid_grid) gj["grid"] = geoid_grid->description();
    if (cfg.geoid.source == GeoidSource::ControlPoints) {
      gj["control_points"] = geoid_points.size();
      gj["epochs_outside_control_points"] = geoid_outside;  // N held at the nearest end point
    }
    out.summary["geoid"] = gj;
  }
  // Fixes excluded as suspected wrong fixes (estimation/wrong_fix.hpp), with their stretches.
  out.summary["gps_wrong_fix"] = {{"enabled", cfg.wrong_fix.enabled}, {"epochs", wrong_fix_total},
                                  {"stretches", wrong_fix_stretches}};
  out.summary["gps_quality_classes"] = quality_classes;
  out.summary["projection_from_run"] = from_run;
  out.summary["blunders"] = {{"cant", blunders_beta}, {"gradient", blunders_alpha}, {"gauge", blunders_gauge}};
  out.summary["observations_used_forward"] = used;
  out.summary["observations_rejected_forward"] = rejected;
  out.summary["worst_time_sigma_us"] = static_cast<double>(worst_sigma.ns()) * 1e-3;
  report(1.0, "done");
  return true;
}

}  // namespace trolley::pipeline
