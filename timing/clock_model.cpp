#include "timing/clock_model.hpp"

#include <algorithm>
#include <cmath>

namespace trolley::timing {
namespace {
constexpr double kMadToSigma = 1.4826;  // sigma / MAD for a Gaussian
double median_inplace(double* v, size_t n) {
  std::nth_element(v, v + n / 2, v + n);
  double m = v[n / 2];
  if (n % 2 == 0) {
    const double lo = *std::max_element(v, v + n / 2);
    m = 0.5 * (m + lo);
  }
  return m;
}
double secs(Duration d) { return static_cast<double>(d.ns()) * 1e-9; }
}  // namespace

const char* clock_state_name(ClockState s) {
  switch (s) {
    case ClockState::Free: return "FREE";
    case ClockState::Coarse: return "COARSE";
    case ClockState::Locking: return "LOCKING";
    case ClockState::Locked: return "LOCKED";
    case ClockState::Holdover: return "HOLDOVER";
  }
  return "UNKNOWN";
}

ClockDiscipline::ClockDiscipline(const ClockModelConfig& cfg) : cfg_(cfg), pairing_(cfg.pairing) { publish(); }

void ClockDiscipline::on_pps(const PpsEdge& e) {
  std::lock_guard lk(mu_);
  if (!e.assert_edge) {
    ++counters_.clear_edges;
    return;
  }
  ++counters_.pulses;
  pairing_.on_pulse(e.t_host, e.source_sequence, e.conversion_uncertainty);
}

void ClockDiscipline::on_time_message(HostTime arrival, GpsTime reported, TimeMessageKind kind) {
  std::lock_guard lk(mu_);
  const auto res = pairing_.on_message({arrival, reported, kind});
  if (reported.ns() % 1000000000 == 0) {
    const auto& h = pairing_.stats().delays;
    const Duration delay = h.count >= 10 ? Duration::from_seconds(h.mean_ms * 1e-3) : cfg_.coarse_delay;
    coarse_off_[coarse_head_] = (reported + delay).ns() - arrival.ns();
    coarse_head_ = (coarse_head_ + 1) % coarse_off_.size();
    if (coarse_n_ < coarse_off_.size()) ++coarse_n_;
    last_message_ = arrival;
    have_message_ = true;
    if (state_ == ClockState::Coarse) publish();
  }
  if (res.pair) accept_pair(*res.pair);
}

double ClockDiscipline::bound_ns_at(HostTime t) const {
  const double k = cfg_.bound_k;
  const double drift_prior = 1e5;  // 100 ppm: any crystal oscillator
  double conv = 0;
  for (size_t i = 0; i < win_n_; ++i) conv = std::max(conv, win_[i].unc_ns);
  const double age = std::fabs(secs(t - last_accepted_));
  return k * fit_.sigma_ns(t, drift_prior) + conv + static_cast<double>(cfg_.bound_floor.ns()) +
         cfg_.holdover_drift_ppm * 1e3 * age;
}

void ClockDiscipline::refit() {
  const double floor_ns = static_cast<double>(
      (win_n_ < static_cast<size_t>(cfg_.lock_min_pulses) ? cfg_.jitter_prior : Duration::from_ns(200)).ns());
  fit_ = fit_line(win_.data(), win_n_, floor_ns, 0.0);
}

void ClockDiscipline::set_state(ClockState s) { state_ = s; }

void ClockDiscipline::restart_with(const FitSample* s, size_t n) {
  std::copy(s, s + n, win_.begin());
  win_n_ = n;
  refit();
  last_accepted_ = HostTime::from_ns(s[n - 1].t_ns);
  consecutive_ = static_cast<int>(n);
  rejects_n_ = 0;
  set_state(ClockState::Locking);
  dirty_ = true;
  counters_.accepted += n;
  publish();
}

void ClockDiscipline::accept_pair(const PulsePair& p) {
  const FitSample smp{p.t_host.ns(), p.gps.ns(), static_cast<double>(p.conversion_uncertainty.ns())};
  if (p.second_step && win_n_ > 0) {
    ++counters_.steps;
    step_pending_ = true;
    restart_with(&smp, 1);
    return;
  }
  if (win_n_ == 0) {
    restart_with(&smp, 1);
    return;
  }
  const double r = fit_.residual_ns(p.t_host, p.gps);
  const double b_at = bound_ns_at(p.t_host);
  bool reject = false;
  if (std::fabs(r) > static_cast<double>(cfg_.hard_limit.ns()) + b_at) {
    ++counters_.rejected_hard;
    reject = true;
  } else if (win_n_ >= static_cast<size_t>(cfg_.mad_min_pulses)) {
    std::array<double, kCap> res{};
    for (size_t i = 0; i < win_n_; ++i)
      res[i] = fit_.residual_ns(HostTime::from_ns(win_[i].t_ns), GpsTime::from_ns(win_[i].g_ns));
    const double med = median_inplace(res.data(), win_n_);
    for (size_t i = 0; i < win_n_; ++i) res[i] = std::fabs(res[i] - med);
    const double mad = median_inplace(res.data(), win_n_);
    const double dt = std::fabs(secs(p.t_host - last_accepted_));
    const double growth = (cfg_.bound_k * fit_.sigma_b() + cfg_.holdover_drift_ppm * 1e3) * dt;
    const double gate = std::max(cfg_.mad_k * kMadToSigma * mad, static_cast<double>(cfg_.mad_floor.ns())) + growth;
    if (std::fabs(r - med) > gate) {
      ++counters_.rejected_mad;
      reject = true;
    }
  }
  if (reject) {
    if (state_ == ClockState::Locking) consecutive_ = 0;
    if (rejects_n_ == rejects_.size()) {
      std::move(rejects_.begin() + 1, rejects_.end(), rejects_.begin());
      --rejects_n_;
    }
    rejects_[rejects_n_++] = smp;
    const size_t need = static_cast<size_t>(cfg_.step_after);
    if (rejects_n_ >= need) {
      const FitSample* c = rejects_.data() + (rejects_n_ - need);
      bool consistent = true;
      for (size_t i = 1; i < need && consistent; ++i) {
        const int64_t dt = c[i].t_ns - c[i - 1].t_ns;
        const double d = std::fabs(static_cast<double>((c[i].g_ns - c[i - 1].g_ns) - dt));
        consistent = d <= 200e-6 * static_cast<double>(dt) + 50e3;  // 200 ppm + 50 us
      }
      if (consistent) {
        ++counters_.steps;
        step_pending_ = true;
        std::array<FitSample, 16> tmp{};
        std::copy(c, c + need, tmp.begin());
        restart_with(tmp.data(), need);
      }
    }
    return;
  }
  const GpsTime before = fit_.predict(p.t_host);
  if (win_n_ == kCap) {
    std::move(win_.begin() + 1, win_.end(), win_.begin());
    --win_n_;
  }
  win_[win_n_++] = smp;
  size_t drop = 0;
  while (drop < win_n_ && smp.t_ns - win_[drop].t_ns > cfg_.window_span.ns()) ++drop;
  if (drop > 0) {
    std::move(win_.begin() + static_cast<std::ptrdiff_t>(drop), win_.begin() + static_cast<std::ptrdiff_t>(win_n_),
              win_.begin());
    win_n_ -= drop;
  }
  refit();
  const GpsTime after = fit_.predict(p.t_host);
  if (std::fabs(static_cast<double>((after - before).ns())) > b_at) {
    ++counters_.steps;
    step_pending_ = true;
  }
  ++counters_.accepted;
  ++consecutive_;
  last_accepted_ = p.t_host;
  rejects_n_ = 0;
  const bool quiet = fit_.rms_ns <= static_cast<double>(cfg_.lock_max_jitter.ns());
  switch (state_) {
    case ClockState::Free:
    case ClockState::Coarse: set_state(ClockState::Locking); break;
    case ClockState::Holdover: set_state(quiet ? ClockState::Locked : ClockState::Locking); break;
    case ClockState::Locking:
      if (consecutive_ >= cfg_.lock_min_pulses && quiet) set_state(ClockState::Locked);
      break;
    case ClockState::Locked:
      if (!quiet) set_state(ClockState::Locking);
      break;
  }
  dirty_ = true;
  publish();
}

void ClockDiscipline::publish() {
  int st = static_cast<int>(state_);
  int64_t ref_host = 0, ref_gps = 0, last = 0, xbar = 0;
  double drift = 0, sa = 0, sb = 0, cst = 0;
  if (state_ == ClockState::Coarse && coarse_n_ > 0) {
    std::array<double, 16> v{};
    for (size_t i = 0; i < coarse_n_; ++i) v[i] = static_cast<double>(coarse_off_[i]);
    const int64_t off = std::llround(median_inplace(v.data(), coarse_n_));
    ref_host = last_message_.ns();
    ref_gps = ref_host + off;
    last = xbar = ref_host;
    sb = 1e5;  // unknown host drift, 100 ppm
    const auto& h = pairing_.stats().delays;
    cst = h.count >= 10 ? std::max(h.max_ms - h.mean_ms, h.mean_ms - h.min_ms) * 1e6 + 10e6
                        : static_cast<double>(cfg_.coarse_bound.ns());
  } else if (state_ == ClockState::Coarse) {
    st = static_cast<int>(ClockState::Free);
  } else if (state_ != ClockState::Free && win_n_ > 0) {
    ref_host = fit_.t_ref;
    ref_gps = fit_.g_ref + std::llround(fit_.a_ns);
    drift = fit_.b_ns_per_s;
    sa = cfg_.bound_k * fit_.s_ns / std::sqrt(static_cast<double>(fit_.n));
    sb = cfg_.bound_k * fit_.sigma_b();
    xbar = fit_.t_ref + std::llround(fit_.xbar_s * 1e9);
    double conv = 0;
    for (size_t i = 0; i < win_n_; ++i) conv = std::max(conv, win_[i].unc_ns);
    cst = conv + static_cast<double>(cfg_.bound_floor.ns());
    last = last_accepted_.ns();
  } else {
    st = static_cast<int>(ClockState::Free);
  }
  const uint64_t s = seq_.load(std::memory_order_relaxed);
  seq_.store(s + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  s_state_.store(st, std::memory_order_relaxed);
  s_ref_host_.store(ref_host, std::memory_order_relaxed);
  s_ref_gps_.store(ref_gps, std::memory_order_relaxed);
  s_last_pulse_.store(last, std::memory_order_relaxed);
  s_drift_.store(drift, std::memory_order_relaxed);
  s_a_.store(sa, std::memory_order_relaxed);
  s_b_.store(sb, std::memory_order_relaxed);
  s_xbar_.store(xbar, std::memory_order_relaxed);
  s_const_.store(cst, std::memory_order_relaxed);
  seq_.store(s + 2, std::memory_order_release);
}

Stamp ClockDiscipline::to_gps(HostTime t) const {
  int st;
  int64_t ref_host, ref_gps, last, xbar;
  double drift, sa, sb, cst;
  for (;;) {
    const uint64_t s1 = seq_.load(std::memory_order_acquire);
    if (s1 & 1u) continue;
    st = s_state_.load(std::memory_order_relaxed);
    ref_host = s_ref_host_.load(std::memory_order_relaxed);
    ref_gps = s_ref_gps_.load(std::memory_order_relaxed);
    last = s_last_pulse_.load(std::memory_order_relaxed);
    drift = s_drift_.load(std::memory_order_relaxed);
    sa = s_a_.load(std::memory_order_relaxed);
    sb = s_b_.load(std::memory_order_relaxed);
    xbar = s_xbar_.load(std::memory_order_relaxed);
    cst = s_const_.load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) == s1) break;
  }
  Stamp out;
  auto state = static_cast<ClockState>(st);
  if (state == ClockState::Free) return out;
  const int64_t age = t.ns() - last;
  const int64_t abs_age = age < 0 ? -age : age;
  if (state == ClockState::Coarse) {
    if (age > cfg_.coarse_timeout.ns()) return out;
  } else {
    if (abs_age > cfg_.holdover_limit.ns()) return out;
    if (state == ClockState::Locked && age > cfg_.holdover_after.ns()) state = ClockState::Holdover;
  }
  const int64_t dt = t.ns() - ref_host;
  out.gps = GpsTime::from_ns(ref_gps + dt + std::llround(drift * static_cast<double>(dt) * 1e-9));
  const double dx = static_cast<double>(t.ns() - xbar) * 1e-9;
  const double b = std::sqrt(sa * sa + sb * sb * dx * dx) + cst +
                   cfg_.holdover_drift_ppm * 1e3 * static_cast<double>(abs_age) * 1e-9;
  out.bound = Duration::from_ns(static_cast<int64_t>(std::ceil(b)));
  out.state = state;
  return out;
}

ModelUpdate ClockDiscipline::make_update(HostTime ref) const {
  ModelUpdate u;
  u.state = state_;
  u.step = step_pending_;
  if (state_ == ClockState::Free) return u;
  const Stamp s = to_gps(ref);
  u.ref_host = ref;
  u.ref_gps = s.gps;
  u.error_bound = s.bound;
  if (state_ != ClockState::Coarse) {
    u.drift_ppm = fit_.b_ns_per_s * 1e-3;
    u.jitter_rms_ns = fit_.rms_ns;
    u.pulses_used = static_cast<uint32_t>(win_n_);
  }
  return u;
}

std::optional<ModelUpdate> ClockDiscipline::poll(HostTime now) {
  std::lock_guard lk(mu_);
  const ClockState prev = state_;
  if (state_ == ClockState::Locking || state_ == ClockState::Locked || state_ == ClockState::Holdover) {
    const Duration age = now - last_accepted_;
    if (state_ == ClockState::Locked && age > cfg_.holdover_after) set_state(ClockState::Holdover);
    if ((state_ == ClockState::Holdover && age > cfg_.holdover_limit) ||
        (state_ == ClockState::Locking && age > cfg_.holdover_after)) {
      set_state(ClockState::Free);
      win_n_ = 0;
      fit_ = {};
    }
  }
  if (state_ == ClockState::Free && have_message_ && now - last_message_ <= cfg_.coarse_timeout && coarse_n_ > 0)
    set_state(ClockState::Coarse);
  if (state_ == ClockState::Coarse && now - last_message_ > cfg_.coarse_timeout) {
    set_state(ClockState::Free);
    coarse_n_ = 0;
  }
  const bool changed = state_ != prev;
  if (changed) publish();
  const bool periodic = (state_ == ClockState::Holdover || state_ == ClockState::Coarse) &&
                        now - last_emit_ >= Duration::from_s(1);
  if (!dirty_ && !changed && !periodic) return std::nullopt;
  const bool at_now = state_ == ClockState::Holdover || state_ == ClockState::Coarse;
  ModelUpdate u = make_update(at_now ? now : HostTime::from_ns(fit_.t_ref));
  dirty_ = false;
  step_pending_ = false;
  last_emit_ = now;
  return u;
}

ClockStatus ClockDiscipline::status(HostTime now) const {
  std::lock_guard lk(mu_);
  ClockStatus s = counters_;
  s.state = state_;
  s.pairing = pairing_.stats();
  s.window_pulses = static_cast<uint32_t>(win_n_);
  if (win_n_ > 0) {
    s.jitter_rms_ns = fit_.rms_ns;
    s.drift_ppm = fit_.b_ns_per_s * 1e-3;
    s.drift_sigma_ppm = fit_.sigma_b() * 1e-3;
    s.last_pulse_age = now - last_accepted_;
  }
  s.error_bound_now = to_gps(now).bound;
  return s;
}

}  // namespace trolley::timing
