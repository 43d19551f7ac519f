#include "processing/pipeline/retime.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "timing/line_fit.hpp"
#include "timing/offline.hpp"

namespace trolley::pipeline {
namespace {

// PPS-disciplined: timing's offline two-sided re-timer (timing/offline.hpp).
class OfflineTimeMap final : public TimeMap {
 public:
  explicit OfflineTimeMap(timing::OfflineTimeline t) : t_(std::move(t)) {}
  std::optional<GpsTime> to_gps(HostTime t, Duration* sigma) const override {
    auto s = t_.at(t);
    if (!s) return std::nullopt;
    if (sigma) *sigma = s->sigma;
    return s->gps;
  }
  const timing::OfflineTimeline& timeline() const { return t_; }

 private:
  timing::OfflineTimeline t_;
};

// COARSE (no PPS): one line through the message arrival times, biased by the receiver's unknown
// output delay; the stated sigma is that bound.
class CoarseTimeMap final : public TimeMap {
 public:
  CoarseTimeMap(timing::LineFit f, HostTime first, HostTime last, Duration bound)
      : f_(f), first_(first), last_(last), bound_(bound) {}
  std::optional<GpsTime> to_gps(HostTime t, Duration* sigma) const override {
    const Duration reach = Duration::from_s(30);
    if (t < first_ - reach || t > last_ + reach) return std::nullopt;
    if (sigma) *sigma = bound_;
    return f_.predict(t);
  }

 private:
  timing::LineFit f_;
  HostTime first_, last_;
  Duration bound_;
};

}  // namespace

std::unique_ptr<TimeMap> build_time_map(const RawRun& run, nlohmann::json& summary, std::string& error) {
  std::vector<timing::OfflinePulse> pulses;
  pulses.reserve(run.pps.size());
  for (const auto& p : run.pps) pulses.push_back({p.t_host, p.source_sequence, p.assert_edge, p.conversion_uncertainty});
  std::vector<timing::TimeMessageIn> messages;
  messages.reserve(run.time_messages.size());
  for (const auto& m : run.time_messages)
    messages.push_back({m.arrival, m.reported, static_cast<timing::TimeMessageKind>(m.kind)});
  summary["pps_pulses"] = pulses.size();
  summary["time_messages"] = messages.size();

  if (!pulses.empty()) {
    auto tl = timing::OfflineTimeline::build(pulses, messages);
    const auto& s = tl.summary();
    summary["method"] = "pps-offline-two-sided";
    summary["pairs"] = s.pairs;
    summary["pairs_used"] = s.used;
    summary["outlier_pulses"] = s.outliers;
    summary["segments"] = s.segments;
    summary["residual_rms_us"] = s.residual_rms_ns * 1e-3;
    summary["drift_ppm"] = s.drift_ppm;
    summary["longest_gap_s"] = s.longest_gap.seconds();
    std::map<std::string, int64_t> anomalies;
    for (const auto& a : tl.anomalies()) anomalies[timing::anomaly_name(a.kind)] += a.count;
    summary["anomalies"] = anomalies;
    if (s.used >= 2) return std::make_unique<OfflineTimeMap>(std::move(tl));
    summary["pps_unusable"] = true;
  }
  // No usable pulses: COARSE, one time message per second.
  std::vector<timing::FitSample> coarse;
  for (const auto& m : run.time_messages) {
    if (!coarse.empty() && coarse.back().g_ns == m.reported.ns()) continue;
    coarse.push_back({m.arrival.ns(), m.reported.ns(), 1.0});
  }
  if (coarse.size() < 2) {
    error = "no timing information: neither PPS pulses paired with time messages nor time messages";
    return nullptr;
  }
  const auto fit = timing::fit_line(coarse.data(), coarse.size(), 1e6);
  // 50 ms: receivers send their sentences 20-900 ms after the second; without the pulse the
  // constant part of that delay is not observable, only its spread. Stated, not estimated.
  const Duration bound = Duration::from_ms(50);
  summary["method"] = "coarse-message-arrival";
  summary["coarse_error_bound_ms"] = 50;
  return std::make_unique<CoarseTimeMap>(fit, HostTime::from_ns(coarse.front().t_ns),
                                         HostTime::from_ns(coarse.back().t_ns), bound);
}

}  // namespace trolley::pipeline
