#pragma once
// Synthetic PPS scenarios with known truth, for tests, the accuracy benchmark and the simulator.
//
// Truth: the host clock runs fast by drift_ppm against GPS, host elapsed = GPS elapsed *
// (1 + drift), anchored at (host0, gps0). Pulse k marks GPS second gps0 + k; its measured host
// stamp is the true host instant plus Gaussian jitter, plus (for a fraction of pulses) a one-sided
// latency spike. Some pulses are missing at random, and one outage removes all pulses for a
// while (messages continue, as when the PPS wire is loose). Optionally the drift wanders
// (random walk per second). A time message for each second
// arrives after the true pulse with a uniform delay. Records are query instants at a fixed rate.
#include <cstdint>
#include <vector>

#include "timing/pairing.hpp"
#include "timing/pps.hpp"

namespace trolley::timing {

struct SyntheticConfig {
  uint64_t seed = 1;
  Duration duration = Duration::from_s(1200);
  double drift_ppm = 35.0;
  /// Random walk of the drift, ppm per sqrt(s) (0: constant drift). A crystal in a slowly
  /// warming box wanders by ~0.001..0.01 ppm/sqrt(s).
  double drift_wander_ppm = 0.0;
  Duration jitter_sigma = Duration::from_us(2);
  double outlier_fraction = 0.001;
  Duration outlier_min = Duration::from_us(50);
  Duration outlier_max = Duration::from_ms(5);
  double missed_fraction = 0.003;
  Duration outage_start = Duration::from_s(600);   ///< after the start
  Duration outage_length = Duration::from_s(30);
  Duration msg_delay_min = Duration::from_ms(80);
  Duration msg_delay_max = Duration::from_ms(400);
  Duration record_interval = Duration::from_ms(50);
  HostTime host0 = HostTime::from_ns(1000000000000);  ///< 1000 s after boot
  GpsTime gps0 = GpsTime::from_ns(1403258400LL * 1000000000LL);  ///< 2024-06-25 10:00:00 GPS
};

struct SyntheticEvent {
  enum Kind : uint8_t { Pulse, Message, Record };
  Kind kind = Record;
  HostTime t;             ///< pulse stamp / message arrival / record instant
  PpsEdge edge;           ///< Pulse
  TimeMessageIn message;  ///< Message
  bool outlier = false;   ///< Pulse: a latency spike was added
};

struct SyntheticRun {
  SyntheticConfig cfg;
  std::vector<SyntheticEvent> events;  ///< sorted by t
  /// True GPS time of host instant t.
  GpsTime truth(HostTime t) const;
  /// Host instant of GPS time g (inverse of truth()).
  HostTime host_of(GpsTime g) const;
  /// With drift wander: host instant of every whole GPS second since gps0, and the drift
  /// (fraction) in the second that starts there. Empty for a constant drift.
  std::vector<int64_t> second_host_ns;
  std::vector<double> second_drift;
};

SyntheticRun make_synthetic_run(const SyntheticConfig& cfg);

}  // namespace trolley::timing
