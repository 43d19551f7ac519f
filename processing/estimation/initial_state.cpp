// trolley::estimation — the initial state of the absolute model's filters from the data.
#include "processing/estimation/detail/initial_state.hpp"

#include <cmath>

namespace trolley::estimation {

double detail::odometer_origin(std::span<const EpochObservations> e) {
  for (const auto& o : e)
    if ((o.mask & kObsOdometer) && std::isfinite(o.odometer_m)) return o.odometer_m;
  return 0.0;
}

StateVector initial_state_from_data(std::span<const EpochObservations> e, const AbsoluteModelParams& p, bool from_end) {
  StateVector x = StateVector::Zero();
  x(kOdometerScale) = p.odometer_scale;
  x(kGradientOffset) = p.gradient_offset_rad;
  const std::size_t n = e.size();
  if (n == 0) return x;
  auto at = [&](std::size_t i) -> const EpochObservations& { return from_end ? e[n - 1 - i] : e[i]; };
  const double t0 = at(0).t.seconds();
  const double l0 = detail::odometer_origin(e);
  // Speed from the odometer: first reading and the first one >= 1 m away.
  double v = 0.0;
  std::size_t io = n;
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsOdometer) { io = i; break; }
  if (io < n) {
    for (std::size_t j = io + 1; j < n; ++j) {
      if (!(at(j).mask & kObsOdometer)) continue;
      const double dl = std::fabs(at(j).odometer_m - at(io).odometer_m);
      const double dts = std::fabs(at(j).t.seconds() - at(io).t.seconds());
      if (dl >= 1.0 && dts > 0) { v = dl / dts / p.odometer_scale; break; }
    }
    x(kChainage) = l0 + (at(io).odometer_m - l0) / p.odometer_scale;
    x(kOdometerPath) = at(io).odometer_m - l0;
  }
  // Position, height, azimuth.
  std::size_t ip = n;
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsPosition) { ip = i; break; }
  double tau = 0.0;
  if (ip < n) {
    for (std::size_t j = ip + 1; j < n; ++j) {
      if (!(at(j).mask & kObsPosition)) continue;
      double dE = at(j).E_m - at(ip).E_m, dN = at(j).N_m - at(ip).N_m;
      if (std::hypot(dE, dN) < 2.0) continue;
      if (from_end) dE = -dE, dN = -dN;
      tau = std::atan2(dE, dN);
      if (v == 0.0) v = std::hypot(dE, dN) / std::fabs(at(j).t.seconds() - at(ip).t.seconds());
      break;
    }
    // Back to the first (last) epoch along the azimuth.
    const double back = (at(ip).t.seconds() - t0) * v * (from_end ? -1.0 : 1.0);
    x(kEasting) = at(ip).E_m - back * std::sin(tau);
    x(kNorthing) = at(ip).N_m - back * std::cos(tau);
  }
  x(kSpeed) = v;
  x(kAzimuth) = tau;
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsHeight) { x(kHeight) = at(i).H_m; break; }
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsCant) { x(kCantAngle) = at(i).beta_rad; break; }
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsGauge) { x(kGauge) = at(i).gauge_m; break; }
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsGradient) { x(kGradient) = at(i).alpha_rad + x(kGradientOffset); break; }
  return x;
}

}  // namespace trolley::estimation
