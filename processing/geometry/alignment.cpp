#include "processing/geometry/alignment.hpp"

#include <algorithm>
#include <cmath>

namespace trolley::geometry {
namespace {

double inv_radius(double r) { return r == 0.0 ? 0.0 : 1.0 / r; }

// Largest piece length h with |a| h <= 0.125 and |b| h^2 <= 0.125, so the heading change over a
// piece stays below 0.25 rad and the series in heading_integral() converges to double precision.
double piece_length(double a, double b, double remaining) {
  double h = remaining;
  if (a != 0.0) h = std::min(h, 0.125 / std::fabs(a));
  if (b != 0.0) h = std::min(h, std::sqrt(0.125 / std::fabs(b)));
  return h;
}

}  // namespace

void heading_integral(double a, double b, double T, double& re, double& im) {
  // T * sum_n i^n / n! * sum_k C(n,k) A^(n-k) B^k / (n+k+1), with A = aT, B = bT^2:
  // the Taylor series of exp(i (A tau + B tau^2)) integrated term by term over tau in [0, 1].
  const double A = a * T, B = b * T * T;
  re = 0.0;
  im = 0.0;
  double powA[24], powB[24];
  powA[0] = powB[0] = 1.0;
  for (int k = 1; k < 24; ++k) {
    powA[k] = powA[k - 1] * A;
    powB[k] = powB[k - 1] * B;
  }
  const double mag = std::fabs(A) + std::fabs(B);
  double inv_fact = 1.0, mag_n = 1.0;
  for (int n = 0; n <= 22; ++n) {
    if (n > 0) {
      inv_fact /= n;
      mag_n *= mag;
      if (mag_n * inv_fact < 1e-19) break;  // remaining terms below double resolution
    }
    double sum = 0.0, binom = 1.0;
    for (int k = 0; k <= n; ++k) {
      if (k > 0) binom = binom * (n - k + 1) / k;
      sum += binom * powA[n - k] * powB[k] / (n + k + 1);
    }
    const double term = sum * inv_fact;
    switch (n % 4) {
      case 0: re += term; break;
      case 1: im += term; break;
      case 2: re -= term; break;
      default: im -= term; break;
    }
  }
  re *= T;
  im *= T;
}

std::optional<Alignment> Alignment::build(const AlignmentSpec& spec, std::string& error) {
  Alignment a;
  a.spec_ = spec;
  if (spec.elements.empty()) {
    error = "elements: at least one horizontal element is required";
    return std::nullopt;
  }
  double s = spec.start_chainage_m, E = spec.start_E_m, N = spec.start_N_m,
         az = spec.start_azimuth_rad;
  for (size_t i = 0; i < spec.elements.size(); ++i) {
    const HElement& el = spec.elements[i];
    if (!(el.length_m > 0.0) || !std::isfinite(el.length_m)) {
      error = "elements[" + std::to_string(i) + "]: length_m must be > 0";
      return std::nullopt;
    }
    ElementStart st{s, E, N, az, 0.0, 0.0};
    switch (el.kind) {
      case HElement::Line: break;
      case HElement::Arc:
        if (el.radius_m == 0.0) {
          error = "elements[" + std::to_string(i) + "]: an arc needs a non-zero radius_m";
          return std::nullopt;
        }
        st.k0 = 1.0 / el.radius_m;
        break;
      case HElement::Clothoid:
        st.k0 = inv_radius(el.radius_start_m);
        st.dk = (inv_radius(el.radius_end_m) - st.k0) / el.length_m;
        break;
    }
    a.starts_.push_back(st);
    const HPoint end = eval(st, el.length_m);
    s += el.length_m;
    E = end.E_m;
    N = end.N_m;
    az = st.az + st.k0 * el.length_m + 0.5 * st.dk * el.length_m * el.length_m;
  }
  a.starts_.push_back({s, E, N, az, 0.0, 0.0});
  double prev = -INFINITY, prev_end = -INFINITY, g_prev = spec.start_grade;
  for (size_t j = 0; j < spec.grades.size(); ++j) {
    const GradeChange& g = spec.grades[j];
    const double L = g.radius_m * std::fabs(g.grade - g_prev);
    if (g.chainage_m <= prev || g.chainage_m - 0.5 * L < prev_end || g.radius_m < 0) {
      error = "grades[" + std::to_string(j) +
              "]: grade changes must increase in chainage and their vertical arcs must not overlap";
      return std::nullopt;
    }
    prev = g.chainage_m;
    prev_end = g.chainage_m + 0.5 * L;
    g_prev = g.grade;
  }
  for (size_t j = 1; j < spec.cant.size(); ++j) {
    if (!(spec.cant[j].chainage_m > spec.cant[j - 1].chainage_m)) {
      error = "cant[" + std::to_string(j) + "]: cant points must increase in chainage";
      return std::nullopt;
    }
  }
  return a;
}

size_t Alignment::element_at(double s) const {
  // starts_ has elements + 1 entries; find the last start <= s among the elements.
  const size_t n = starts_.size() - 1;
  auto it = std::upper_bound(starts_.begin(), starts_.begin() + static_cast<std::ptrdiff_t>(n), s,
                             [](double v, const ElementStart& e) { return v < e.s; });
  if (it == starts_.begin()) return 0;
  return static_cast<size_t>(it - starts_.begin()) - 1;
}

HPoint Alignment::point(double s) const {
  const ElementStart& first = starts_.front();
  const ElementStart& last = starts_.back();
  if (s <= first.s || starts_.size() < 2) {
    const double d = s - first.s;
    return {first.E + d * std::sin(first.az), first.N + d * std::cos(first.az), first.az,
            s == first.s ? first.k0 : 0.0};
  }
  if (s > last.s) {
    const double d = s - last.s;
    return {last.E + d * std::sin(last.az), last.N + d * std::cos(last.az), last.az, 0.0};
  }
  const ElementStart& st = starts_[element_at(s)];
  return eval(st, s - st.s);
}

HPoint Alignment::eval(const ElementStart& st, double u) {
  const double b = 0.5 * st.dk;
  // z = N + iE, dz/dt = exp(i az(t)); integrate piece by piece from the element start.
  double zN = st.N, zE = st.E, th = st.az, t = 0.0;
  while (t < u) {
    const double a = st.k0 + st.dk * t;
    const double h = piece_length(a, b, u - t);
    double re = 0, im = 0;
    heading_integral(a, b, h, re, im);
    const double c = std::cos(th), sn = std::sin(th);
    zN += c * re - sn * im;
    zE += sn * re + c * im;
    th += a * h + b * h * h;
    t += h;
  }
  return {zE, zN, st.az + st.k0 * u + b * u * u, st.k0 + st.dk * u};
}

double Alignment::curvature(double s) const {
  if (s < starts_.front().s || s > starts_.back().s) return 0.0;
  const ElementStart& st = starts_[element_at(s)];
  return st.k0 + st.dk * (s - st.s);
}

double Alignment::height(double s) const {
  double c = spec_.start_chainage_m, H = spec_.start_H_m, g = spec_.start_grade;
  for (const GradeChange& gc : spec_.grades) {
    const double L = gc.radius_m * std::fabs(gc.grade - g);
    if (s < gc.chainage_m - 0.5 * L) break;
    const double H_pvi = H + g * (gc.chainage_m - c);
    if (s < gc.chainage_m + 0.5 * L) {
      const double x = s - (gc.chainage_m - 0.5 * L);
      return H + g * (s - c) + (gc.grade - g) / (2.0 * L) * x * x;
    }
    H = H_pvi;
    c = gc.chainage_m;
    g = gc.grade;
  }
  return H + g * (s - c);
}

double Alignment::gradient(double s) const {
  double g = spec_.start_grade;
  for (const GradeChange& gc : spec_.grades) {
    const double L = gc.radius_m * std::fabs(gc.grade - g);
    if (s < gc.chainage_m - 0.5 * L) break;
    if (s < gc.chainage_m + 0.5 * L) return g + (gc.grade - g) / L * (s - (gc.chainage_m - 0.5 * L));
    g = gc.grade;
  }
  return g;
}

double Alignment::vertical_curvature(double s) const {
  double g = spec_.start_grade;
  for (const GradeChange& gc : spec_.grades) {
    const double L = gc.radius_m * std::fabs(gc.grade - g);
    if (s < gc.chainage_m - 0.5 * L) break;
    if (s < gc.chainage_m + 0.5 * L) return (gc.grade - g) / L;
    g = gc.grade;
  }
  return 0.0;
}

double Alignment::cant_mm(double s) const {
  const auto& c = spec_.cant;
  if (c.empty()) return 0.0;
  if (s <= c.front().chainage_m) return c.front().cant_mm;
  if (s >= c.back().chainage_m) return c.back().cant_mm;
  auto it = std::upper_bound(c.begin(), c.end(), s,
                             [](double v, const CantPoint& p) { return v < p.chainage_m; });
  const CantPoint& p1 = *it;
  const CantPoint& p0 = *(it - 1);
  return p0.cant_mm + (p1.cant_mm - p0.cant_mm) * (s - p0.chainage_m) / (p1.chainage_m - p0.chainage_m);
}

double Alignment::cant_rate_mm_per_m(double s) const {
  const auto& c = spec_.cant;
  if (c.size() < 2 || s < c.front().chainage_m || s >= c.back().chainage_m) return 0.0;
  auto it = std::upper_bound(c.begin(), c.end(), s,
                             [](double v, const CantPoint& p) { return v < p.chainage_m; });
  const CantPoint& p1 = *it;
  const CantPoint& p0 = *(it - 1);
  return (p1.cant_mm - p0.cant_mm) / (p1.chainage_m - p0.chainage_m);
}

Station Alignment::station(double E_m, double N_m, std::optional<double> hint_s) const {
  double s;
  if (hint_s) {
    s = std::clamp(*hint_s, start_chainage(), end_chainage());
  } else {
    // Coarse scan, then Newton on the tangential component.
    const double step = std::max(0.5, length() / 20000.0);
    double best = INFINITY;
    s = start_chainage();
    for (double x = start_chainage(); x <= end_chainage() + 1e-9; x += step) {
      const HPoint p = point(x);
      const double d = std::hypot(E_m - p.E_m, N_m - p.N_m);
      if (d < best) { best = d; s = x; }
    }
  }
  for (int it = 0; it < 50; ++it) {
    const HPoint p = point(s);
    const double dE = E_m - p.E_m, dN = N_m - p.N_m;
    const double along = dE * std::sin(p.azimuth_rad) + dN * std::cos(p.azimuth_rad);
    const double across = dE * std::cos(p.azimuth_rad) - dN * std::sin(p.azimuth_rad);
    // d(along)/ds = -1 + kappa * across (the tangent turns towards the right normal).
    const double denom = 1.0 - p.curvature_per_m * across;
    const double ds = along / (std::fabs(denom) > 1e-6 ? denom : 1.0);
    s += ds;
    if (std::fabs(ds) < 1e-11) break;
  }
  const HPoint p = point(s);
  const double dE = E_m - p.E_m, dN = N_m - p.N_m;
  return {s, dE * std::cos(p.azimuth_rad) - dN * std::sin(p.azimuth_rad)};
}

}  // namespace trolley::geometry
