#include "timing/pairing.hpp"

#include <cmath>

namespace trolley::timing {
namespace {
constexpr int64_t kS = 1000000000;
int64_t round_seconds(Duration d) {
  const int64_t n = d.ns();
  return n >= 0 ? (n + kS / 2) / kS : -((-n + kS / 2) / kS);
}
}  // namespace

const char* pair_reject_name(PairReject r) {
  switch (r) {
    case PairReject::None: return "none";
    case PairReject::NearEdge: return "near_window_edge";
    case PairReject::OutsideWindow: return "outside_window";
    case PairReject::BeforePulse: return "message_before_pulse";
    case PairReject::NoPulse: return "no_pulse";
    case PairReject::DoublePulse: return "double_pulse";
    case PairReject::WrongSecond: return "wrong_second";
    case PairReject::Fractional: return "fractional_second";
  }
  return "unknown";
}

void DelayHistogram::add(Duration d) {
  const double ms = static_cast<double>(d.ns()) * 1e-6;
  int64_t bin = d.ns() / kBinNs;
  if (bin < 0) bin = 0;
  if (bin > kBins) bin = kBins;
  ++bins[static_cast<size_t>(bin)];
  if (count == 0 || ms < min_ms) min_ms = ms;
  if (count == 0 || ms > max_ms) max_ms = ms;
  ++count;
  sum_ += ms;
  sum2_ += ms * ms;
  const double n = static_cast<double>(count);
  mean_ms = sum_ / n;
  const double var = sum2_ / n - mean_ms * mean_ms;
  rms_ms = var > 0 ? std::sqrt(var) : 0.0;
}

PulsePairing::PulsePairing(const PairingConfig& cfg) : cfg_(cfg) {}

void PulsePairing::settle_pending(std::optional<HostTime> next_pulse) {
  if (!pending_outside_) return;
  // "Soon" = sooner than any message following its pulse inside the window could have come.
  Duration soon = Duration::from_s(1) - cfg_.window_max;
  if (soon < cfg_.window_min) soon = cfg_.window_min;
  const bool before = next_pulse && *next_pulse > *pending_outside_ &&
                      *next_pulse - *pending_outside_ <= soon + cfg_.guard;
  const PairReject r = before ? PairReject::BeforePulse : pending_reason_;
  ++stats_.rejected[static_cast<size_t>(r)];
  settled_ = Settled{*pending_outside_, r};
  pending_outside_.reset();
}

void PulsePairing::on_pulse(HostTime t_host, uint64_t sequence, Duration unc) {
  settle_pending(t_host);
  ++stats_.pulses;
  ring_[static_cast<size_t>(head_)] = Pulse{t_host, sequence, unc, false, GpsTime{}};
  head_ = (head_ + 1) % kRing;
  if (count_ < kRing) ++count_;
}

void PulsePairing::reject(PairReject r, PairResult& res) {
  res.reject = r;
  ++stats_.rejected[static_cast<size_t>(r)];
}

PairResult PulsePairing::on_message(const TimeMessageIn& m) {
  settle_pending(std::nullopt);
  ++stats_.messages;
  PairResult res;
  if (m.reported.ns() % kS != 0) {
    reject(PairReject::Fractional, res);
    return res;
  }
  // Pulses before the message, newest first.
  Pulse* in_window[kRing];
  int n_in = 0;
  std::optional<Duration> closest;
  for (int i = 0; i < count_; ++i) {
    Pulse& p = ring_[static_cast<size_t>((head_ - 1 - i + 2 * kRing) % kRing)];
    if (p.t > m.arrival) continue;
    const Duration d = m.arrival - p.t;
    if (!closest || d < *closest) closest = d;
    if (d >= cfg_.window_min && d <= cfg_.window_max) in_window[n_in++] = &p;
  }
  if (n_in >= 2) {
    reject(PairReject::DoublePulse, res);
    return res;
  }
  if (n_in == 0) {
    // Count once the next pulse shows whether the message came just before it.
    res.reject = closest && *closest < Duration::from_ms(1500) ? PairReject::OutsideWindow : PairReject::NoPulse;
    if (closest && *closest < cfg_.window_min) {
      ++stats_.rejected[static_cast<size_t>(res.reject)];
    } else {
      pending_outside_ = m.arrival;
      pending_reason_ = res.reject;
    }
    return res;
  }
  Pulse& p = *in_window[0];
  const Duration d = m.arrival - p.t;
  if (d < cfg_.window_min + cfg_.guard || d > cfg_.window_max - cfg_.guard) {
    reject(PairReject::NearEdge, res);
    return res;
  }
  if (p.paired) {
    if (p.second == m.reported) {
      res.confirmation = true;
      ++stats_.confirmations;
    } else {
      reject(PairReject::WrongSecond, res);
    }
    return res;
  }
  PulsePair pair{p.t, m.reported, d, p.unc, p.seq, false};
  auto consistent = [](const PulsePair& a, const PulsePair& b) {
    return round_seconds(b.gps - a.gps) == round_seconds(b.t_host - a.t_host) && b.t_host > a.t_host;
  };
  if (last_good_ && !consistent(*last_good_, pair)) {
    if (n_candidates_ > 0 && !consistent(candidates_[static_cast<size_t>(n_candidates_ - 1)], pair))
      n_candidates_ = 0;
    if (n_candidates_ < static_cast<int>(candidates_.size())) candidates_[static_cast<size_t>(n_candidates_++)] = pair;
    if (n_candidates_ < cfg_.resync_count) {
      reject(PairReject::WrongSecond, res);
      return res;
    }
    pair.second_step = true;
    ++stats_.second_steps;
  } else if (last_good_) {
    const int64_t k = round_seconds(pair.t_host - last_good_->t_host);
    if (k > 1) stats_.skipped_seconds += static_cast<uint64_t>(k - 1);
  }
  n_candidates_ = 0;
  p.paired = true;
  p.second = m.reported;
  last_good_ = pair;
  ++stats_.paired;
  stats_.delays.add(d);
  res.pair = pair;
  return res;
}

}  // namespace trolley::timing
