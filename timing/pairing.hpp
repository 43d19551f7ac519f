#pragma once
// Pairing a PPS pulse with the GPS second it marks.
//
// Rule ("message follows pulse"): a receiver emits its time message for second S after the pulse
// that marks S. A message with integer second S arriving at host time t_msg pairs with the one
// assert edge at t_pulse whose delay d = t_msg - t_pulse lies in [window_min + guard,
// window_max - guard]. Everything else is rejected and counted, never silently assigned:
//   near edge     d within `guard` of a window edge (a slightly different delay would pair with
//                 the neighbouring pulse or with none: ambiguous by construction);
//   outside       the closest preceding pulse is outside the window;
//   before pulse  no pulse in the window, and a pulse followed the message within
//                 max(window_min, 1 s - window_max) + guard (a receiver that sends its sentence
//                 ahead of the pulse);
//   no pulse      no pulse at all in the second before the message (missing pulse);
//   double pulse  two pulses in the window (the message cannot tell which is on time);
//   wrong second  S disagrees with the last accepted pair: consecutive paired seconds must step by
//                 exactly round(host interval / 1 s), i.e. by one per pulse. After `resync_count`
//                 mutually consistent pairs disagreeing with the old sequence, the new sequence is
//                 accepted and a second step is reported (receiver restart, leap mishandling);
//   fractional    S is not a whole second (10 Hz receivers): not a pulse marker.
// A pulse that carried a pair already accepts further messages of the same second (another
// sentence kind) as confirmations; a different second on it is a wrong second.
// Delays of accepted pairs go into a histogram (10 ms bins, 0..1 s) with mean/RMS/min/max.
// Allocation-free after construction.
#include <array>
#include <cstdint>
#include <optional>

#include "timing/time.hpp"

namespace trolley::timing {

/// Which sentence reported a GPS second. Values mirror log::TimeMessageKind.
enum class TimeMessageKind : uint8_t { Zda = 1, Rmc = 2, Gga = 3, Pjk = 4, Ggk = 5, Gns = 6, Other = 255 };

/// A time message: mirrors log::TimeMessage plus the header's arrival time.
struct TimeMessageIn {
  HostTime arrival;  ///< host time of the first byte
  GpsTime reported;  ///< the GPS epoch the message reports
  TimeMessageKind kind = TimeMessageKind::Other;
};

struct PairingConfig {
  Duration window_min = Duration::from_ms(20);
  Duration window_max = Duration::from_ms(900);
  /// Margin inside each window edge; a delay closer to an edge is rejected as ambiguous.
  /// 5 ms: well above the jitter of message arrival stamps (a few 100 us), well below the gap
  /// between typical delays and the edges.
  Duration guard = Duration::from_ms(5);
  /// New-sequence pairs needed before a jump of the GPS second is accepted.
  int resync_count = 3;
};

/// A pulse paired with its second.
struct PulsePair {
  HostTime t_host;        ///< the pulse (assert edge) in CLOCK_MONOTONIC
  GpsTime gps;            ///< the whole GPS second it marks
  Duration delay;         ///< message arrival - pulse
  Duration conversion_uncertainty;
  uint64_t pulse_sequence = 0;
  bool second_step = false;  ///< the GPS second sequence was re-synchronised at this pair
};

enum class PairReject : uint8_t {
  None = 0,
  NearEdge,
  OutsideWindow,
  BeforePulse,
  NoPulse,
  DoublePulse,
  WrongSecond,
  Fractional,
};
const char* pair_reject_name(PairReject r);

/// Delay statistics of accepted pairs.
struct DelayHistogram {
  static constexpr int kBins = 100;                  ///< 10 ms bins over [0, 1 s)
  static constexpr int64_t kBinNs = 10000000;
  std::array<uint32_t, kBins + 1> bins{};            ///< last bin: >= 1 s
  uint64_t count = 0;
  double mean_ms = 0.0;
  double rms_ms = 0.0;    ///< standard deviation of the delay
  double min_ms = 0.0;
  double max_ms = 0.0;
  void add(Duration d);

 private:
  double sum_ = 0.0, sum2_ = 0.0;
};

struct PairingStats {
  uint64_t pulses = 0;           ///< assert edges seen
  uint64_t messages = 0;         ///< time messages seen
  uint64_t paired = 0;           ///< pulses paired
  uint64_t confirmations = 0;    ///< further messages agreeing with an already paired pulse
  uint64_t skipped_seconds = 0;  ///< whole seconds between consecutive pairs that got no pair
  uint64_t second_steps = 0;     ///< accepted re-synchronisations of the GPS second
  std::array<uint64_t, 8> rejected{};  ///< indexed by PairReject
  DelayHistogram delays;
  uint64_t rejected_total() const {
    uint64_t n = 0;
    for (auto v : rejected) n += v;
    return n;
  }
};

/// Result of offering one message.
struct PairResult {
  std::optional<PulsePair> pair;  ///< a new pair
  PairReject reject = PairReject::None;
  bool confirmation = false;
};

/// Feed pulses and messages in host-time order (live: as they come; offline: merged by time).
class PulsePairing {
 public:
  explicit PulsePairing(const PairingConfig& cfg = {});
  const PairingConfig& config() const { return cfg_; }

  /// An assert edge. Clear edges must not be passed. May settle an earlier message as
  /// "before pulse" (counted in stats()).
  void on_pulse(HostTime t_host, uint64_t sequence = 0, Duration conversion_uncertainty = {});
  PairResult on_message(const TimeMessageIn& m);
  /// End of input: counts a message still waiting for its category.
  void finish() { settle_pending(std::nullopt); }
  const PairingStats& stats() const { return stats_; }
  /// A rejection decided late (a message whose category needed the next pulse): arrival time
  /// and final category. Cleared when read; for offline anomaly reports.
  struct Settled {
    HostTime arrival;
    PairReject reason;
  };
  std::optional<Settled> take_settled() {
    auto s = settled_;
    settled_.reset();
    return s;
  }

 private:
  std::optional<Settled> settled_;
  struct Pulse {
    HostTime t;
    uint64_t seq;
    Duration unc;
    bool paired;
    GpsTime second;
  };
  void reject(PairReject r, PairResult& res);

  PairingConfig cfg_;
  PairingStats stats_;
  static constexpr int kRing = 8;
  std::array<Pulse, kRing> ring_{};
  int count_ = 0;  // pulses stored (<= kRing), newest at (head_ - 1)
  int head_ = 0;
  std::optional<PulsePair> last_good_;
  std::array<PulsePair, 8> candidates_{};  // consistent pairs disagreeing with last_good_
  int n_candidates_ = 0;
  std::optional<HostTime> pending_outside_;  // a message rejected as outside, may be "before pulse"
  PairReject pending_reason_ = PairReject::None;
  void settle_pending(std::optional<HostTime> next_pulse);
};

}  // namespace trolley::timing
