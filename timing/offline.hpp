#pragma once
// Offline re-timing: the host -> GPS mapping of a whole run, from its logged PPS events and time
// messages, for post-processing (`trolley-log timing`, `export --retime`, processing's re-time
// stage).
//
// What it adds over the live model: the live model can only use past pulses and must
// extrapolate to "now"; offline, every epoch is fitted with pulses on both sides.
//   1. Re-pair all pulses and messages (timing/pairing.hpp, same rule and window as live) and
//      list every anomaly with its time: missed pulses (source sequence gaps and seconds without
//      a pair), double pulses, wrong seconds, messages before the pulse, near-edge and
//      outside-window messages, second steps.
//   2. Reject outlier pulses two-sidedly: on each side of a pair, the offsets (gps - host) of its
//      `outlier_neighbours` neighbours are detrended by the median of their consecutive slopes;
//      the pair is an outlier if it deviates from their median by more than
//      max(mad_k * 1.4826 * MAD, mad_floor) on both sides (or on the only side it has), so the
//      first pair after a genuine offset step is not taken for an outlier.
//   3. Split into segments where the offset jumps between consecutive pairs by more than the
//      jitter, drift and gap explain (an offset step), or at a second step: no fit crosses them.
//   4. For each interval between consecutive pairs, fit a weighted line through up to
//      `side_pulses` pairs on each side (within max_span and the segment) — interpolation
//      across PPS gaps. Uncertainty: sigma = the line's standard error at t; bound =
//      bound_k * sigma + conversion + floor + drift_change_ppm * (distance to the nearest pair);
//      extrapolation at a segment end grows the same way up to max_extrapolation, beyond which
//      the time is unknown.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "timing/line_fit.hpp"
#include "timing/pairing.hpp"
#include "timing/pps.hpp"

namespace trolley::timing {

struct OfflineConfig {
  PairingConfig pairing;
  int side_pulses = 30;
  Duration max_span = Duration::from_s(600);
  int outlier_neighbours = 15;
  double mad_k = 5.0;
  Duration mad_floor = Duration::from_us(5);
  double bound_k = 4.0;
  Duration bound_floor = Duration::from_ns(100);
  double drift_change_ppm = 1.0;
  Duration max_extrapolation = Duration::from_s(300);
  /// An offset change between consecutive pairs beyond this (plus 200 ppm x interval) is a step.
  Duration step_threshold = Duration::from_us(200);
};

enum class AnomalyKind : uint8_t {
  MissedPulses,    ///< count = edges missing in the source's sequence
  UnpairedSeconds, ///< count = whole seconds between consecutive pairs without a pair
  NearEdge,
  OutsideWindow,
  BeforePulse,
  NoPulse,
  DoublePulse,
  WrongSecond,
  Fractional,
  OutlierPulse,    ///< value_ns = deviation from the neighbours
  SecondStep,      ///< the GPS second sequence jumped (re-synchronised)
  OffsetStep,      ///< value_ns = offset jump between consecutive pairs
};
const char* anomaly_name(AnomalyKind k);

struct Anomaly {
  AnomalyKind kind;
  HostTime t_host;
  int64_t count = 1;
  double value_ns = 0.0;
};

/// Re-timed GPS time of one host instant.
struct OfflineStamp {
  GpsTime gps;
  Duration sigma;      ///< 1-sigma of the fitted line at t
  Duration bound;      ///< |true - gps| <= bound
  bool interpolated;   ///< pairs on both sides (false: extrapolated at a segment end)
};

struct OfflineSummary {
  uint64_t pulses = 0, messages = 0, pairs = 0, used = 0, outliers = 0, segments = 0;
  double residual_rms_ns = 0.0;  ///< RMS of used pairs against their two-sided fit
  double drift_ppm = 0.0;        ///< mean over the run
  Duration longest_gap;          ///< longest interval between used pairs
  PairingStats pairing;
};

/// A logged PPS edge (mirror of log::PpsEvent + header host time).
struct OfflinePulse {
  HostTime t_host;
  uint64_t sequence = 0;
  bool assert_edge = true;
  Duration conversion_uncertainty;
};

class OfflineTimeline {
 public:
  /// Inputs in any order (sorted here).
  static OfflineTimeline build(std::span<const OfflinePulse> pulses, std::span<const TimeMessageIn> messages,
                               const OfflineConfig& cfg = {});
  /// nullopt when t is outside every segment's reach.
  std::optional<OfflineStamp> at(HostTime t) const;
  const std::vector<Anomaly>& anomalies() const { return anomalies_; }
  const OfflineSummary& summary() const { return summary_; }
  /// The used pairs (after outlier rejection), in time order.
  const std::vector<FitSample>& pairs() const { return used_; }

 private:
  OfflineConfig cfg_;
  std::vector<FitSample> used_;
  std::vector<int> segment_;       // segment id of each used pair
  std::vector<LineFit> fits_;      // fits_[i]: interval (used_[i], used_[i+1]); last: after the end
  LineFit before_first_;
  std::vector<LineFit> seg_start_fits_;  // one-sided fit at the start of each segment
  std::vector<Anomaly> anomalies_;
  OfflineSummary summary_;
};

}  // namespace trolley::timing
