#pragma once
// The daemon's time keeping: one thread that reads the configured PPS source, feeds PPS edges
// and the receivers' time messages to the live clock model (timing/), logs every edge as a
// PpsEvent record (source "pps") and every model update as a ClockModel record (source 0), and
// serves HostTime -> GpsTime to every producer as the RingSinks' GpsStamper.
#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "daq/core/config.hpp"
#include "daq/core/proxy_sink.hpp"
#include "daq/log/records.hpp"
#include "daq/log/ring_sink.hpp"

namespace trolley::timing {
class PpsSource;
}

namespace trolley::daq {

class TimingService final : public log::GpsStamper {
 public:
  /// `pps_sink` receives PpsEvent records, `daemon_sink` ClockModel records.
  TimingService(const TimingConfig& cfg, ProxySink& pps_sink, ProxySink& daemon_sink);
  ~TimingService() override;

  /// Opens the PPS source (none: nothing to open). False with `error` ("timing.pps_path: ...").
  bool open(std::string& error);
  void start();
  void stop();

  /// A receiver reported a GPS second (called on the driver's thread; never blocks for long).
  void on_time_message(HostTime arrival, const log::TimeMessage& msg);

  /// GpsStamper: the live model; kUnknownTimeNs until it has a fix.
  int64_t gps_ns(HostTime t, uint32_t& flags) const override;

  /// For status: {state, pps_source, pulses, jitter_ns, drift_ppm, error_bound_ns, ...}.
  nlohmann::json status() const;
  /// Warning from applying the thread's real-time settings ("" if none).
  std::string rt_warning() const;
  /// Clock state name ("free", "coarse", "locking", "locked", "holdover").
  std::string state_name() const;

 private:
  struct Impl;
  void run(std::stop_token st);
  TimingConfig cfg_;
  ProxySink& pps_sink_;
  ProxySink& daemon_sink_;
  std::unique_ptr<Impl> impl_;
  std::jthread thread_;
};

}  // namespace trolley::daq
