#pragma once
// The live clock model HostTime -> GpsTime ("clock discipline").
//
// Pulses and time messages are paired (timing/pairing.hpp); each pair (t_host, GPS second) is a
// sample of the host clock against GPS. The model is a weighted straight line over a sliding
// window of accepted samples (timing/line_fit.hpp):
//     gps(t) = ref_gps + (t - ref_host) * (1 + drift_ppm * 1e-6)
// which is exactly log::ClockModelState's form. A new sample is accepted only if
//   |r| <= hard_limit + B(t)                           (hard limit, r = sample - prediction), and
//   |r - median(r_window)| <= max(mad_k * 1.4826 * MAD, mad_floor) + G(t)  (median/MAD gate,
//                                                         once mad_min_pulses are in the window)
// with G(t) the bound's growth since the last accepted sample. 1.4826 * MAD estimates sigma for
// Gaussian jitter; mad_k = 5 rejects a true pulse with probability ~6e-7.
//
// States (timing/clock_state.hpp, also the ClockModel record's state byte):
//   FREE      nothing known: to_gps() says unknown.
//   COARSE    no PPS, only message arrival times: gps = arrival + nominal delay, bound stated
//             (coarse_bound, or the spread of delays measured while PPS was present).
//   LOCKING   samples accepted, fewer than lock_min_pulses consecutive or jitter too high.
//   LOCKED    lock_min_pulses consecutive samples and fit jitter RMS <= lock_max_jitter.
//   HOLDOVER  LOCKED, but no accepted sample for holdover_after: the last drift is
//             extrapolated and the bound grows by elapsed * (k * sigma_drift + holdover_drift_ppm).
//   -> FREE (or COARSE) once the last sample is older than holdover_limit.
// Error bound at t (what every Stamp carries):
//   B(t) = k * sigma_line(t) + conversion_uncertainty + floor + holdover_drift_ppm * |t - t_last|
// with sigma_line the fit's standard error at t (grows linearly with extrapolation) and k = bound_k.
// No silent jumps: when accepting a sample moves the model at that instant by more than the bound
// it had there, or after `step_after` consecutive rejected but mutually consistent samples force a
// restart, the next ModelUpdate has step = true.
//
// Threads: on_pps / on_time_message / poll / status from any threads (serialised by a mutex;
// they run at message rate). to_gps() is lock-free (a seqlock over an atomic snapshot) and
// cheap: it is called on every record.
#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>

#include "timing/clock_state.hpp"
#include "timing/line_fit.hpp"
#include "timing/pairing.hpp"
#include "timing/pps.hpp"

namespace trolley::timing {


struct ClockModelConfig {
  PairingConfig pairing;
  /// Sliding window: 60 s keeps the drift estimate good to ~0.02 ppm at 2 us jitter while a
  /// crystal's temperature drift (~0.1 ppm/min in a warming cabinet) stays below the jitter.
  Duration window_span = Duration::from_s(60);
  int lock_min_pulses = 10;
  Duration lock_max_jitter = Duration::from_us(50);
  Duration holdover_after = Duration::from_ms(2500);  ///< two missed pulses
  Duration holdover_limit = Duration::from_s(300);    ///< bound ~0.3 ms at 1 ppm: then FREE
  double mad_k = 5.0;
  int mad_min_pulses = 5;
  Duration mad_floor = Duration::from_us(5);
  Duration hard_limit = Duration::from_ms(1);
  /// k of the bound: 4 sigma (Gaussian coverage 99.994 %) keeps >= 99 % coverage even with the
  /// scatter estimate itself uncertain from a 60-sample window.
  double bound_k = 4.0;
  Duration bound_floor = Duration::from_ns(100);
  /// Unmodelled drift change allowed for (crystal temperature and ageing), ppm.
  double holdover_drift_ppm = 1.0;
  /// Scatter assumed while LOCKING (fewer than lock_min_pulses): conservative.
  Duration jitter_prior = Duration::from_us(10);
  int step_after = 5;
  /// COARSE: nominal message delay after the second, its bound, and how long a COARSE model
  /// lives without messages. Receiver dependent; 100 +- 100 ms covers NMEA at >= 9600 Bd.
  Duration coarse_delay = Duration::from_ms(100);
  Duration coarse_bound = Duration::from_ms(100);
  Duration coarse_timeout = Duration::from_s(5);
};

/// One model update (mirrors log::ClockModelState field by field).
struct ModelUpdate {
  ClockState state = ClockState::Free;
  HostTime ref_host;
  GpsTime ref_gps;
  double drift_ppm = 0.0;
  Duration error_bound;     ///< bound at ref_host
  double jitter_rms_ns = 0.0;
  uint32_t pulses_used = 0;
  bool step = false;
};

/// A GPS time for one host instant.
struct Stamp {
  GpsTime gps;      ///< valid unless state == Free
  Duration bound;   ///< |true - gps| <= bound (at the model's stated confidence)
  ClockState state = ClockState::Free;
  bool known() const { return state != ClockState::Free; }
};

struct ClockStatus {
  ClockState state = ClockState::Free;
  double jitter_rms_ns = 0.0;
  double drift_ppm = 0.0;
  double drift_sigma_ppm = 0.0;
  std::optional<Duration> last_pulse_age;  ///< since the last accepted pulse
  Duration error_bound_now;
  PairingStats pairing;
  uint64_t pulses = 0;           ///< assert edges seen
  uint64_t clear_edges = 0;      ///< clear edges seen (ignored by the model)
  uint64_t accepted = 0;
  uint64_t rejected_hard = 0;
  uint64_t rejected_mad = 0;
  uint64_t steps = 0;
  uint32_t window_pulses = 0;
};

class ClockDiscipline {
 public:
  explicit ClockDiscipline(const ClockModelConfig& cfg = {});
  const ClockModelConfig& config() const { return cfg_; }

  void on_pps(const PpsEdge& edge);
  void on_time_message(HostTime arrival, GpsTime reported, TimeMessageKind kind);
  /// Time-driven transitions; returns an update when the model changed (after a new sample, a
  /// state change, and once per second in HOLDOVER/COARSE so the log shows the growing bound).
  std::optional<ModelUpdate> poll(HostTime now);
  /// Lock-free; any thread.
  Stamp to_gps(HostTime t) const;
  ClockStatus status(HostTime now) const;

 private:
  struct Snapshot;
  void accept_pair(const PulsePair& p);
  void refit();
  void restart_with(const FitSample* s, size_t n);
  void publish();
  void set_state(ClockState s);
  double bound_ns_at(HostTime t) const;  // under the mutex, from the current fit
  ModelUpdate make_update(HostTime ref) const;

  ClockModelConfig cfg_;
  mutable std::mutex mu_;
  PulsePairing pairing_;
  static constexpr size_t kCap = 256;
  std::array<FitSample, kCap> win_{};
  size_t win_n_ = 0;
  LineFit fit_;
  ClockState state_ = ClockState::Free;
  HostTime last_accepted_;
  int consecutive_ = 0;
  std::array<FitSample, 16> rejects_{};
  size_t rejects_n_ = 0;
  bool dirty_ = false;
  bool step_pending_ = false;
  HostTime last_emit_;
  ClockStatus counters_;
  // COARSE
  std::array<int64_t, 16> coarse_off_{};  // reported + delay - arrival, ns
  size_t coarse_n_ = 0, coarse_head_ = 0;
  HostTime last_message_;
  bool have_message_ = false;

  // Seqlock snapshot for to_gps().
  std::atomic<uint64_t> seq_{0};
  std::atomic<int> s_state_{0};
  std::atomic<int64_t> s_ref_host_{0}, s_ref_gps_{0}, s_last_pulse_{0};
  std::atomic<double> s_drift_{0.0};       // ns/s
  std::atomic<double> s_a_{0.0};           // k * s / sqrt(n), ns
  std::atomic<double> s_b_{0.0};           // k * sigma_b, ns/s
  std::atomic<int64_t> s_xbar_{0};         // host time of the fit centroid
  std::atomic<double> s_const_{0.0};       // conversion + floor (+ coarse bound), ns
};

}  // namespace trolley::timing
