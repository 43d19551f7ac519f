#include "timing/offline.hpp"

#include <algorithm>
#include <cmath>

namespace trolley::timing {
namespace {
constexpr double kMadToSigma = 1.4826;

double median_of(std::vector<double>& v) {
  const size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n / 2), v.end());
  double m = v[n / 2];
  if (n % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n / 2)));
  return m;
}

AnomalyKind kind_of(PairReject r) {
  switch (r) {
    case PairReject::NearEdge: return AnomalyKind::NearEdge;
    case PairReject::OutsideWindow: return AnomalyKind::OutsideWindow;
    case PairReject::BeforePulse: return AnomalyKind::BeforePulse;
    case PairReject::NoPulse: return AnomalyKind::NoPulse;
    case PairReject::DoublePulse: return AnomalyKind::DoublePulse;
    case PairReject::WrongSecond: return AnomalyKind::WrongSecond;
    case PairReject::Fractional: return AnomalyKind::Fractional;
    case PairReject::None: break;
  }
  return AnomalyKind::OutsideWindow;
}

struct Pair {
  FitSample s;
  bool second_step;
};
}  // namespace

const char* anomaly_name(AnomalyKind k) {
  switch (k) {
    case AnomalyKind::MissedPulses: return "missed_pulses";
    case AnomalyKind::UnpairedSeconds: return "unpaired_seconds";
    case AnomalyKind::NearEdge: return "near_window_edge";
    case AnomalyKind::OutsideWindow: return "outside_window";
    case AnomalyKind::BeforePulse: return "message_before_pulse";
    case AnomalyKind::NoPulse: return "no_pulse";
    case AnomalyKind::DoublePulse: return "double_pulse";
    case AnomalyKind::WrongSecond: return "wrong_second";
    case AnomalyKind::Fractional: return "fractional_second";
    case AnomalyKind::OutlierPulse: return "outlier_pulse";
    case AnomalyKind::SecondStep: return "second_step";
    case AnomalyKind::OffsetStep: return "offset_step";
  }
  return "unknown";
}

OfflineTimeline OfflineTimeline::build(std::span<const OfflinePulse> pulses_in, std::span<const TimeMessageIn> msgs_in,
                                       const OfflineConfig& cfg) {
  OfflineTimeline tl;
  tl.cfg_ = cfg;
  auto& an = tl.anomalies_;
  std::vector<OfflinePulse> pulses;
  for (const auto& p : pulses_in)
    if (p.assert_edge) pulses.push_back(p);
  std::stable_sort(pulses.begin(), pulses.end(), [](auto& a, auto& b) { return a.t_host < b.t_host; });
  std::vector<TimeMessageIn> msgs(msgs_in.begin(), msgs_in.end());
  std::stable_sort(msgs.begin(), msgs.end(), [](auto& a, auto& b) { return a.arrival < b.arrival; });
  tl.summary_.pulses = pulses.size();
  tl.summary_.messages = msgs.size();
  for (size_t i = 1; i < pulses.size(); ++i) {
    const uint64_t a = pulses[i - 1].sequence, b = pulses[i].sequence;
    if (a != 0 && b > a + 1) an.push_back({AnomalyKind::MissedPulses, pulses[i].t_host, static_cast<int64_t>(b - a - 1), 0});
  }

  // 1. Re-pair in host-time order (a pulse before a message at the same instant).
  PulsePairing pairing(cfg.pairing);
  std::vector<Pair> pairs;
  auto take = [&] {
    if (auto s = pairing.take_settled()) an.push_back({kind_of(s->reason), s->arrival, 1, 0});
  };
  size_t ip = 0, im = 0;
  while (ip < pulses.size() || im < msgs.size()) {
    if (im >= msgs.size() || (ip < pulses.size() && pulses[ip].t_host <= msgs[im].arrival)) {
      const auto& p = pulses[ip++];
      pairing.on_pulse(p.t_host, p.sequence, p.conversion_uncertainty);
      take();
    } else {
      const auto& m = msgs[im++];
      const uint64_t before = pairing.stats().rejected_total();
      const PairResult r = pairing.on_message(m);
      const auto settled = pairing.take_settled();
      if (settled) an.push_back({kind_of(settled->reason), settled->arrival, 1, 0});
      if (pairing.stats().rejected_total() - before > (settled ? 1u : 0u)) an.push_back({kind_of(r.reject), m.arrival, 1, 0});
      if (r.pair) {
        pairs.push_back({{r.pair->t_host.ns(), r.pair->gps.ns(), static_cast<double>(r.pair->conversion_uncertainty.ns())},
                         r.pair->second_step});
        if (r.pair->second_step) an.push_back({AnomalyKind::SecondStep, r.pair->t_host, 1, 0});
      }
    }
  }
  pairing.finish();
  take();
  tl.summary_.pairing = pairing.stats();
  tl.summary_.pairs = pairs.size();
  for (size_t i = 1; i < pairs.size(); ++i) {
    const int64_t k = (pairs[i].s.g_ns - pairs[i - 1].s.g_ns) / 1000000000;
    if (k > 1 && !pairs[i].second_step)
      an.push_back({AnomalyKind::UnpairedSeconds, HostTime::from_ns(pairs[i].s.t_ns), k - 1, 0});
  }
  if (pairs.empty()) return tl;

  // Second-step segments (offsets jump by whole seconds there).
  std::vector<int> sseg(pairs.size(), 0);
  for (size_t i = 1; i < pairs.size(); ++i) sseg[i] = sseg[i - 1] + (pairs[i].second_step ? 1 : 0);
  const int64_t t0 = pairs[0].s.t_ns, g0 = pairs[0].s.g_ns;
  auto X = [&](const FitSample& s) { return static_cast<double>(s.t_ns - t0) * 1e-9; };
  auto Y = [&](const FitSample& s) { return static_cast<double>((s.g_ns - g0) - (s.t_ns - t0)); };

  // 2. Two-sided outlier rejection: a pair is an outlier only if it disagrees with its left
  //    neighbours AND with its right neighbours (each side judged alone, where it has enough),
  //    so that the first pairs after a genuine offset step are not mistaken for outliers.
  std::vector<char> outlier(pairs.size(), 0);
  const int K = cfg.outlier_neighbours;
  std::vector<double> slopes, e, dev;
  std::vector<size_t> nb;
  // Deviation test against the neighbours on one side (dir = -1 left, +1 right): 1 outlier,
  // 0 consistent, -1 not enough neighbours. `d_out` gets the deviation.
  auto side_test = [&](size_t i, int dir, double& d_out) -> int {
    nb.clear();
    for (int d = 1; d <= K; ++d) {
      const auto j = static_cast<std::ptrdiff_t>(i) + dir * d;
      if (j < 0 || j >= static_cast<std::ptrdiff_t>(pairs.size())) break;
      if (sseg[static_cast<size_t>(j)] != sseg[i]) break;
      nb.push_back(static_cast<size_t>(j));
    }
    if (nb.size() < 4) return -1;
    slopes.clear();
    for (size_t k = 1; k < nb.size(); ++k) {
      const double dx = X(pairs[nb[k]].s) - X(pairs[nb[k - 1]].s);
      if (dx != 0) slopes.push_back((Y(pairs[nb[k]].s) - Y(pairs[nb[k - 1]].s)) / dx);
    }
    if (slopes.empty()) return -1;
    const double m = median_of(slopes);
    e.clear();
    for (size_t j : nb) e.push_back(Y(pairs[j].s) - m * (X(pairs[j].s) - X(pairs[i].s)));
    const double med = median_of(e);
    dev.clear();
    for (double v : e) dev.push_back(std::fabs(v - med));
    const double mad = median_of(dev);
    d_out = Y(pairs[i].s) - med;
    return std::fabs(d_out) > std::max(cfg.mad_k * kMadToSigma * mad, static_cast<double>(cfg.mad_floor.ns())) ? 1 : 0;
  };
  for (size_t i = 0; i < pairs.size(); ++i) {
    double dl = 0, dr = 0;
    const int l = side_test(i, -1, dl), r = side_test(i, +1, dr);
    if ((l == 1 && r != 0) || (r == 1 && l != 0)) {
      outlier[i] = 1;
      an.push_back({AnomalyKind::OutlierPulse, HostTime::from_ns(pairs[i].s.t_ns), 1, l == 1 ? dl : dr});
    }
  }
  std::vector<int> used_sseg;
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (outlier[i]) continue;
    tl.used_.push_back(pairs[i].s);
    used_sseg.push_back(sseg[i]);
  }
  tl.summary_.outliers = pairs.size() - tl.used_.size();
  tl.summary_.used = tl.used_.size();
  const auto& u = tl.used_;
  const size_t n = u.size();
  if (n == 0) return tl;

  // 3. Segments: second steps and offset steps.
  tl.segment_.assign(n, 0);
  for (size_t i = 1; i < n; ++i) {
    int seg = tl.segment_[i - 1];
    if (used_sseg[i] != used_sseg[i - 1]) {
      ++seg;
    } else {
      slopes.clear();
      for (size_t k = (i > static_cast<size_t>(K) ? i - static_cast<size_t>(K) : 0) + 1; k < i; ++k) {
        if (tl.segment_[k - 1] != seg || tl.segment_[k] != seg) continue;
        const double dx = X(u[k]) - X(u[k - 1]);
        if (dx > 0) slopes.push_back((Y(u[k]) - Y(u[k - 1])) / dx);
      }
      if (slopes.size() >= 3) {
        const double b = median_of(slopes);
        const double dx = X(u[i]) - X(u[i - 1]);
        const double jump = (Y(u[i]) - Y(u[i - 1])) - b * dx;
        if (std::fabs(jump) > static_cast<double>(cfg.step_threshold.ns()) + 2.0 * cfg.drift_change_ppm * 1e3 * dx) {
          ++seg;
          an.push_back({AnomalyKind::OffsetStep, HostTime::from_ns(u[i].t_ns), 1, jump});
        }
      }
    }
    tl.segment_[i] = seg;
  }
  tl.summary_.segments = static_cast<uint64_t>(tl.segment_.back() + 1);

  // 4. Fits per interval, plus the one-sided fits at segment ends.
  const auto side = static_cast<size_t>(cfg.side_pulses);
  auto fit_range = [&](size_t lo_i, size_t hi_i, int64_t t_lo, int64_t t_hi) {  // inclusive, time-limited
    std::vector<FitSample> s;
    for (size_t k = lo_i; k <= hi_i; ++k)
      if (u[k].t_ns >= t_lo && u[k].t_ns <= t_hi) s.push_back(u[k]);
    return fit_line(s.data(), s.size(), 200.0, 0.0);
  };
  const int64_t span = cfg.max_span.ns();
  tl.fits_.resize(n);
  size_t seg_start = 0;
  for (size_t i = 0; i < n; ++i) {
    if (i > 0 && tl.segment_[i] != tl.segment_[i - 1]) seg_start = i;
    size_t seg_end = i;
    while (seg_end + 1 < n && tl.segment_[seg_end + 1] == tl.segment_[i]) ++seg_end;
    const size_t lo = std::max(seg_start, i + 1 >= side ? i + 1 - side : 0);
    if (i + 1 < n && tl.segment_[i + 1] == tl.segment_[i]) {
      const size_t hi = std::min(seg_end, i + side);
      tl.fits_[i] = fit_range(lo, hi, u[i].t_ns - span, u[i + 1].t_ns + span);
    } else {
      // Segment end: one-sided (the last `side` pairs of the segment).
      tl.fits_[i] = fit_range(lo, i, u[i].t_ns - span, u[i].t_ns);
    }
  }
  {
    size_t hi = 0;
    while (hi + 1 < n && hi + 1 < side && tl.segment_[hi + 1] == 0) ++hi;
    tl.before_first_ = fit_range(0, hi, u[0].t_ns, u[0].t_ns + span);
  }
  tl.seg_start_fits_.clear();
  for (size_t i = 0; i < n; ++i) {
    if (i == 0 || tl.segment_[i] != tl.segment_[i - 1]) {
      size_t hi = i;
      while (hi + 1 < n && hi + 1 < i + side && tl.segment_[hi + 1] == tl.segment_[i]) ++hi;
      tl.seg_start_fits_.push_back(fit_range(i, hi, u[i].t_ns, u[i].t_ns + span));
    }
  }

  // Summary figures.
  double r2 = 0, bsum = 0;
  Duration gap{};
  for (size_t i = 0; i < n; ++i) {
    const LineFit& f = tl.fits_[i];
    const double r = f.residual_ns(HostTime::from_ns(u[i].t_ns), GpsTime::from_ns(u[i].g_ns));
    r2 += r * r;
    bsum += f.b_ns_per_s;
    if (i > 0) gap = std::max(gap, Duration::from_ns(u[i].t_ns - u[i - 1].t_ns));
  }
  tl.summary_.residual_rms_ns = std::sqrt(r2 / static_cast<double>(n));
  tl.summary_.drift_ppm = bsum / static_cast<double>(n) * 1e-3;
  tl.summary_.longest_gap = gap;
  std::stable_sort(an.begin(), an.end(), [](const Anomaly& a, const Anomaly& b) { return a.t_host < b.t_host; });
  return tl;
}

std::optional<OfflineStamp> OfflineTimeline::at(HostTime t) const {
  const size_t n = used_.size();
  if (n == 0) return std::nullopt;
  const auto it = std::upper_bound(used_.begin(), used_.end(), t.ns(),
                                   [](int64_t v, const FitSample& s) { return v < s.t_ns; });
  const LineFit* f = nullptr;
  int64_t dist = 0;
  double conv = 0;
  bool interp = false;
  if (it == used_.begin()) {
    f = &before_first_;
    dist = used_[0].t_ns - t.ns();
    conv = used_[0].unc_ns;
  } else {
    const size_t i = static_cast<size_t>(it - used_.begin()) - 1;
    if (i + 1 < n && segment_[i + 1] == segment_[i]) {
      f = &fits_[i];
      dist = std::min(t.ns() - used_[i].t_ns, used_[i + 1].t_ns - t.ns());
      conv = std::max(used_[i].unc_ns, used_[i + 1].unc_ns);
      interp = true;
    } else if (i + 1 < n && used_[i + 1].t_ns - t.ns() < t.ns() - used_[i].t_ns) {
      f = &seg_start_fits_[static_cast<size_t>(segment_[i + 1])];
      dist = used_[i + 1].t_ns - t.ns();
      conv = used_[i + 1].unc_ns;
    } else {
      f = &fits_[i];
      dist = t.ns() - used_[i].t_ns;
      conv = used_[i].unc_ns;
    }
  }
  if (!interp && dist > cfg_.max_extrapolation.ns()) return std::nullopt;
  if (!f->ok()) return std::nullopt;
  OfflineStamp s;
  s.gps = f->predict(t);
  const double sigma = f->sigma_ns(t);
  s.sigma = Duration::from_ns(static_cast<int64_t>(std::ceil(sigma)));
  const double b = cfg_.bound_k * sigma + conv + static_cast<double>(cfg_.bound_floor.ns()) +
                   cfg_.drift_change_ppm * 1e3 * static_cast<double>(dist) * 1e-9;
  s.bound = Duration::from_ns(static_cast<int64_t>(std::ceil(b)));
  s.interpolated = interp;
  return s;
}

}  // namespace trolley::timing
