#include "processing/pipeline/stages/epoch_products.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "processing/numeric/numeric.hpp"

namespace trolley::pipeline {

const std::vector<EpochField>& epoch_fields() {
#define TROLLEY_EPOCH_FIELD(f) EpochField{#f, &EpochRow::f}
  static const std::vector<EpochField> fields = {
      TROLLEY_EPOCH_FIELD(t_gps_s), TROLLEY_EPOCH_FIELD(chainage_m), TROLLEY_EPOCH_FIELD(E_m),
      TROLLEY_EPOCH_FIELD(N_m), TROLLEY_EPOCH_FIELD(H_m), TROLLEY_EPOCH_FIELD(azimuth_rad),
      TROLLEY_EPOCH_FIELD(curvature_per_m), TROLLEY_EPOCH_FIELD(cant_mm), TROLLEY_EPOCH_FIELD(twist_mm_per_m),
      TROLLEY_EPOCH_FIELD(gauge_mm), TROLLEY_EPOCH_FIELD(gradient_mrad), TROLLEY_EPOCH_FIELD(speed_m_s),
      TROLLEY_EPOCH_FIELD(odometer_scale), TROLLEY_EPOCH_FIELD(gradient_offset_mrad),
      TROLLEY_EPOCH_FIELD(sigma_chainage_m), TROLLEY_EPOCH_FIELD(sigma_E_m), TROLLEY_EPOCH_FIELD(sigma_N_m),
      TROLLEY_EPOCH_FIELD(sigma_H_m), TROLLEY_EPOCH_FIELD(sigma_azimuth_rad), TROLLEY_EPOCH_FIELD(sigma_curvature_per_m),
      TROLLEY_EPOCH_FIELD(sigma_cant_mm), TROLLEY_EPOCH_FIELD(sigma_gauge_mm), TROLLEY_EPOCH_FIELD(sigma_gradient_mrad),
      TROLLEY_EPOCH_FIELD(sigma_speed_m_s), TROLLEY_EPOCH_FIELD(sigma_odometer_scale),
      TROLLEY_EPOCH_FIELD(sigma_gradient_offset_mrad), TROLLEY_EPOCH_FIELD(sigma_twist_mm_per_m),
      TROLLEY_EPOCH_FIELD(pass), TROLLEY_EPOCH_FIELD(gps_gap_s), TROLLEY_EPOCH_FIELD(bridged)};
#undef TROLLEY_EPOCH_FIELD
  return fields;
}

void add_epoch_columns(products::Table& t) {
  for (const auto& f : epoch_fields()) t.add(f.name);
}

EpochRow epoch_row(const PreparedPass& P, const PassSolution& S, const estimation::Estimates& est, size_t s,
                   double base_mm, const ProcessingConfig& cfg) {
  using namespace estimation;
  const Eigen::Index c = static_cast<Eigen::Index>(s);
  auto x = [&](int st) { return est.x(st, c); };
  auto sg = [&](int st) { return est.sigma(st, c); };
  const double nan = std::nan("");
  const double dir = P.dir;
  const double beta = x(kCantAngle);
  EpochRow r;
  r.t_gps_s = S.obs[s].t.seconds();
  r.chainage_m = P.pass.start_m + dir * x(kChainage);
  r.E_m = x(kEasting);
  r.N_m = x(kNorthing);
  r.H_m = x(kHeight);
  r.azimuth_rad = numeric::wrap_pi_remainder(x(kAzimuth) + (dir < 0 ? numeric::kPi : 0.0));
  r.curvature_per_m = dir * x(kCurvature);
  r.cant_mm = base_mm * std::sin(beta);
  r.twist_mm_per_m = nan;  // add_twist, from cant over chainage
  r.sigma_twist_mm_per_m = nan;
  r.gauge_mm = 1e3 * x(kGauge);
  r.gradient_mrad = 1e3 * dir * x(kGradient);
  r.speed_m_s = dir * x(kSpeed);
  r.odometer_scale = x(kOdometerScale);
  r.gradient_offset_mrad = 1e3 * dir * x(kGradientOffset);
  r.sigma_chainage_m = sg(kChainage);
  r.sigma_E_m = sg(kEasting);
  r.sigma_N_m = sg(kNorthing);
  r.sigma_H_m = sg(kHeight);
  r.sigma_azimuth_rad = sg(kAzimuth);
  r.sigma_curvature_per_m = sg(kCurvature);
  r.sigma_cant_mm = base_mm * std::abs(std::cos(beta)) * sg(kCantAngle);
  r.sigma_gauge_mm = 1e3 * sg(kGauge);
  r.sigma_gradient_mrad = 1e3 * sg(kGradient);
  r.sigma_speed_m_s = sg(kSpeed);
  r.sigma_odometer_scale = sg(kOdometerScale);
  r.sigma_gradient_offset_mrad = 1e3 * sg(kGradientOffset);
  r.pass = P.number;
  const double gap = S.res.position_gap_s.size() > c ? S.res.position_gap_s[c] : nan;
  r.gps_gap_s = std::isfinite(gap) ? gap : 1e9;
  r.bridged = gap > cfg.bridged_gap_s ? 1.0 : 0.0;
  return r;
}

void append_pass_rows(products::Table& t, const PreparedPass& P, const PassSolution& S, const estimation::Estimates& est,
                      double base_mm, const ProcessingConfig& cfg) {
  const size_t first_row = t.rows(), n = P.slots.size();
  // Column references looked up once; every column grows by n rows: reserved once (no
  // doubling, no 2x capacity).
  const auto& fields = epoch_fields();
  std::vector<std::vector<double>*> cols;
  cols.reserve(fields.size());
  for (const auto& f : fields) cols.push_back(&t.col(f.name)), cols.back()->reserve(first_row + n);
  for (size_t s = 0; s < n; ++s) {
    const EpochRow r = epoch_row(P, S, est, s, base_mm, cfg);
    for (size_t f = 0; f < fields.size(); ++f) cols[f]->push_back(r.*(fields[f].field));
  }
  add_twist(t, first_row, cfg.twist_base_m);
}

void add_twist(products::Table& t, size_t first_row, double twist_base_m) {
  // On the pass's own chainage axis (made increasing for the interpolation). Its sigma treats the
  // two cants as independent: an upper bound, since smoothed cants 3 m apart are positively
  // correlated.
  const auto& chain_all = t.col("chainage_m");
  const auto& cant_all = t.col("cant_mm");
  const auto& sig_all = t.col("sigma_cant_mm");
  auto& twist = t.col("twist_mm_per_m");
  auto& twist_sig = t.col("sigma_twist_mm_per_m");
  const size_t n = t.rows() - first_row;
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  auto chain = [&](size_t k) { return chain_all[first_row + k]; };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return chain(a) < chain(b); });
  std::vector<double> cs, cc, csig;
  for (size_t k : order) {
    if (!cs.empty() && chain(k) <= cs.back()) continue;
    cs.push_back(chain(k));
    cc.push_back(cant_all[first_row + k]);
    csig.push_back(sig_all[first_row + k]);
  }
  const double hb = 0.5 * twist_base_m;
  for (size_t s = 0; s < n; ++s) {
    const double a = numeric::interp(cs, cc, chain(s) - hb), b = numeric::interp(cs, cc, chain(s) + hb);
    const double sa = numeric::interp(cs, csig, chain(s) - hb), sb = numeric::interp(cs, csig, chain(s) + hb);
    twist[first_row + s] = (b - a) / twist_base_m;
    twist_sig[first_row + s] = std::sqrt(sa * sa + sb * sb) / twist_base_m;
  }
}

void add_raw_columns(products::Table& raw_adc, products::Table& raw_gps) {
  for (const char* c : {"t_gps_s", "pass", "cant_mm", "gauge_mm", "gradient_mrad"}) raw_adc.add(c);
  for (const char* c : {"t_gps_s", "pass", "E_m", "N_m", "H_m", "quality"}) raw_gps.add(c);
}

void append_raw_rows(products::Table& raw_adc, products::Table& raw_gps, const PreparedPass& P, const PassSolution& S,
                     const Reconstruction& rec, const GpsFixes& gps, double base_mm) {
  const auto& A = P.A;
  for (Eigen::Index i = 0; i < A.u.size(); ++i) {
    raw_adc.col("t_gps_s").push_back((P.t0 + Duration::from_seconds(A.u[i])).seconds());
    raw_adc.col("pass").push_back(P.number);
    const Eigen::Index r = static_cast<Eigen::Index>(A.idx[static_cast<size_t>(i)]);
    raw_adc.col("cant_mm").push_back(base_mm * std::sin(rec.beta_raw[r]));
    raw_adc.col("gauge_mm").push_back(1e3 * rec.gauge.gauge_m[r]);
    raw_adc.col("gradient_mrad").push_back(1e3 * rec.alpha_raw[r]);
  }
  for (Eigen::Index k = 0; k < P.u_g.size(); ++k) {
    const auto& g = gps.fixes[P.gsel[static_cast<size_t>(k)]];
    raw_gps.col("t_gps_s").push_back(g.t.seconds());
    raw_gps.col("pass").push_back(P.number);
    raw_gps.col("E_m").push_back(S.raw_E[k]);
    raw_gps.col("N_m").push_back(S.raw_N[k]);
    raw_gps.col("H_m").push_back(S.raw_H[k]);
    raw_gps.col("quality").push_back(g.quality);
  }
}

}  // namespace trolley::pipeline
