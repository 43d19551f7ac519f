#pragma once
// Stage 2, re-time: the host -> GPS mapping for every record, from the logged PPS events and
// the receiver's time messages (decoded again from the raw NMEA), by timing's offline two-sided
// fit. Records carry the uncertainty of their GPS time onward.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "processing/pipeline/load.hpp"
#include "timing/time.hpp"

namespace trolley::pipeline {

class TimeMap {
 public:
  virtual ~TimeMap() = default;
  /// GPS time of a host time and its 1-sigma uncertainty; nullopt outside what the run's
  /// timing information covers.
  virtual std::optional<GpsTime> to_gps(HostTime t, Duration* sigma = nullptr) const = 0;
};

/// Builds the map for a loaded run. Summary: method, pulses used, anomalies, RMS residuals.
/// nullptr with `error` when the run has no usable timing at all.
std::unique_ptr<TimeMap> build_time_map(const RawRun& run, nlohmann::json& summary, std::string& error);

}  // namespace trolley::pipeline
