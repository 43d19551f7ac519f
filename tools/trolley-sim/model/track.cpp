#include "tools/trolley-sim/model/track.hpp"

#include <algorithm>
#include <cmath>

#include "tools/trolley-sim/model/random.hpp"

namespace trolley::sim {
namespace {

// Moving average over `half` samples each side (edges use the available samples).
std::vector<double> moving_average(const std::vector<double>& x, size_t half) {
  std::vector<double> out(x.size());
  std::vector<double> cum(x.size() + 1, 0.0);
  for (size_t i = 0; i < x.size(); ++i) cum[i + 1] = cum[i] + x[i];
  for (size_t i = 0; i < x.size(); ++i) {
    const size_t lo = i >= half ? i - half : 0;
    const size_t hi = std::min(x.size(), i + half + 1);
    out[i] = (cum[hi] - cum[lo]) / static_cast<double>(hi - lo);
  }
  return out;
}

// Smooth bump 0..1..0 over |x| < half_len (raised cosine).
double bump(double x, double half_len) {
  if (std::fabs(x) >= half_len) return 0.0;
  return 0.5 * (1.0 + std::cos(M_PI * x / half_len));
}

}  // namespace

double Track::Profile::value(double s, double s0, double ds) const {
  if (v.empty()) return 0.0;
  const double x = (s - s0) / ds;
  if (x <= 0) return v.front();
  const size_t i = static_cast<size_t>(x);
  if (i + 1 >= v.size()) return v.back();
  const double f = x - static_cast<double>(i);
  return v[i] + f * (v[i + 1] - v[i]);
}

double Track::Profile::slope(double s, double s0, double ds) const {
  if (v.size() < 2) return 0.0;
  const double x = (s - s0) / ds;
  if (x <= 0 || x >= static_cast<double>(v.size() - 1)) return 0.0;
  const size_t i = static_cast<size_t>(x);
  return (v[i + 1] - v[i]) / ds;
}

bool Track::build(const Scenario& sc, uint64_t seed, double min_s, double max_s,
                  std::string& error) {
  std::string e;
  design_ = geometry::Alignment::build(sc.track, e);
  if (!design_) {
    error = "track." + e;
    return false;
  }
  err_ = sc.errors;
  grid_s0_ = std::min(min_s, design_->start_chainage()) - 150.0;
  const double end = std::max(max_s, design_->end_chainage()) + 150.0;
  const size_t n = static_cast<size_t>((end - grid_s0_) / grid_ds_) + 2;
  const ErrorComponent* comps[4] = {&err_.slew, &err_.lift, &err_.cant, &err_.gauge};
  Profile* profs[4] = {&slew_, &lift_, &cant_, &gauge_};
  for (int c = 0; c < 4; ++c) {
    const double rw = comps[c]->random_walk_mm_per_sqrt_m;
    if (rw <= 0) continue;
    Rng rng(seed, 100 + static_cast<uint64_t>(c));
    std::vector<double> x(n);
    double acc = 0;
    const double step = rw * std::sqrt(grid_ds_);
    for (size_t i = 0; i < n; ++i) {
      acc += step * rng.normal();
      x[i] = acc;
    }
    const size_t short_half = static_cast<size_t>(1.5 / grid_ds_);   // 3 m window
    const size_t long_half = static_cast<size_t>(100.0 / grid_ds_);  // 200 m window
    std::vector<double> lp = moving_average(moving_average(x, short_half), short_half);
    std::vector<double> trend = moving_average(lp, long_half);
    for (size_t i = 0; i < n; ++i) lp[i] -= trend[i];
    profs[c]->v = std::move(lp);
  }
  return true;
}

double Track::error_mm(const ErrorComponent& c, const Profile& p, double s) const {
  double v = p.value(s, grid_s0_, grid_ds_);
  for (const Sinusoid& q : c.sinusoids)
    v += q.amplitude_mm * std::sin(2.0 * M_PI * s / q.wavelength_m + q.phase_rad);
  return v;
}

double Track::error_rate(const ErrorComponent& c, const Profile& p, double s) const {
  double v = p.slope(s, grid_s0_, grid_ds_);
  for (const Sinusoid& q : c.sinusoids) {
    const double k = 2.0 * M_PI / q.wavelength_m;
    v += q.amplitude_mm * k * std::cos(k * s + q.phase_rad);
  }
  return v;
}

TrackPoint Track::attitude_at(double s) const {
  TrackPoint p;
  const geometry::Alignment& d = *design_;
  p.cant_mm = d.cant_mm(s) + error_mm(err_.cant, cant_, s);
  p.twist_mm_per_m = d.cant_rate_mm_per_m(s) + error_rate(err_.cant, cant_, s);
  for (const TwistFault& f : err_.twists) {
    const double x = s - f.chainage_m;
    if (std::fabs(x) < f.length_m) {
      p.cant_mm += f.cant_mm * (1.0 - std::fabs(x) / f.length_m);
      p.twist_mm_per_m += (x < 0 ? 1.0 : -1.0) * f.cant_mm / f.length_m;
    }
  }
  p.lift_mm = error_mm(err_.lift, lift_, s);
  double lift_rate = error_rate(err_.lift, lift_, s);
  for (const WeldSeam& w : err_.welds) {
    const double b = bump(s - w.chainage_m, 0.5 * w.length_m);
    p.lift_mm += w.lift_mm * b;
    p.weld_spike_mm += w.gauge_spike_mm * b;
  }
  p.gradient = d.gradient(s) + 1e-3 * lift_rate;
  p.slew_mm = error_mm(err_.slew, slew_, s);
  // The real axis' curvature: the design's plus the slew's second derivative (slew and curvature
  // both positive to the right). The random-walk part is piecewise linear on its grid, so its
  // second derivative is taken as a central difference of the slope over +-1 m (the profile is
  // band-limited to >= 3 m wavelengths, which this passes); sinusoids exactly.
  constexpr double h = 1.0;
  double slew_dd = (slew_.slope(s + h, grid_s0_, grid_ds_) - slew_.slope(s - h, grid_s0_, grid_ds_)) / (2 * h);
  for (const Sinusoid& q : err_.slew.sinusoids) {
    const double k = 2.0 * M_PI / q.wavelength_m;
    slew_dd -= q.amplitude_mm * k * k * std::sin(k * s + q.phase_rad);
  }
  p.curvature_per_m = d.curvature(s) + 1e-3 * slew_dd;
  p.azimuth_rad = 0;  // filled by at()
  p.gauge_mm = d.spec().gauge_mm + error_mm(err_.gauge, gauge_, s);
  return p;
}

TrackPoint Track::at(double s) const {
  TrackPoint p = attitude_at(s);
  const geometry::HPoint h = design_->point(s);
  const double slew_m = 1e-3 * p.slew_mm;
  // Slew positive to the right of the direction of increasing chainage.
  p.E_m = h.E_m + slew_m * std::cos(h.azimuth_rad);
  p.N_m = h.N_m - slew_m * std::sin(h.azimuth_rad);
  p.azimuth_rad = h.azimuth_rad + 1e-3 * error_rate(err_.slew, slew_, s);
  p.H_m = design_->height(s) + 1e-3 * p.lift_mm;
  return p;
}

}  // namespace trolley::sim
