#include "daq/core/timing_service.hpp"

#include <vector>

#include "daq/core/journal.hpp"
#include "daq/core/system.hpp"
#include "timing/clock_model.hpp"
#include "timing/pps.hpp"
#include "timing/pps_gpio.hpp"
#include "timing/pps_kernel.hpp"
#include "timing/pps_socket.hpp"

namespace trolley::daq {

struct TimingService::Impl {
  explicit Impl(const timing::ClockModelConfig& c) : clock(c) {}
  timing::ClockDiscipline clock;         // thread-safe itself; to_gps() lock-free
  std::unique_ptr<timing::PpsSource> pps;
  mutable std::mutex mu;                 // guards the counters below
  uint64_t messages = 0;
  uint64_t updates = 0;
  std::string rt_warning;
  uint64_t pulses = 0;
  HostTime last_pulse;
  std::string last_error;
  std::string last_state;
  std::vector<std::byte> scratch;
};

TimingService::TimingService(const TimingConfig& cfg, ProxySink& pps_sink, ProxySink& daemon_sink)
    : cfg_(cfg), pps_sink_(pps_sink), daemon_sink_(daemon_sink), impl_([&] {
        timing::ClockModelConfig c;
        c.pairing.window_min = cfg.pair_min;
        c.pairing.window_max = cfg.pair_max;
        c.lock_min_pulses = cfg.lock_min_pulses;
        return std::make_unique<Impl>(c);
      }()) {
  impl_->scratch.reserve(256);
}

TimingService::~TimingService() { stop(); }

bool TimingService::open(std::string& error) {
  if (cfg_.pps == "none") return true;
  if (cfg_.pps == "socket") {
    auto s = std::make_unique<timing::SocketPpsSource>(cfg_.pps_path);
    if (!s->ok()) {
      error = "timing.pps_path: " + cfg_.pps_path + ": " + s->last_error();
      return false;
    }
    impl_->pps = std::move(s);
  } else if (cfg_.pps == "kernel") {
    auto api = timing::open_kernel_pps(cfg_.pps_path, cfg_.pps_clear_edge, error);
    if (!api) {
      error = "timing.pps_path: " + cfg_.pps_path + ": " + error;
      return false;
    }
    impl_->pps = std::make_unique<timing::KernelPpsSource>(std::move(api), cfg_.pps_clear_edge);
  } else if (cfg_.pps == "gpio") {
    timing::GpioPpsConfig gc;
    gc.assert_rising = !cfg_.pps_clear_edge;
    int fd = -1;
    auto line = timing::request_gpio_pps_line(cfg_.pps_path, static_cast<unsigned>(cfg_.pps_gpio_line), gc, fd, error);
    if (!line) {
      error = "timing.pps_path: " + cfg_.pps_path + " line " + std::to_string(cfg_.pps_gpio_line) + ": " + error;
      return false;
    }
    impl_->pps = std::make_unique<timing::GpioPpsSource>(fd, gc, std::move(line));
  }
  return true;
}

void TimingService::start() {
  thread_ = std::jthread([this](std::stop_token st) { run(st); });
}

void TimingService::stop() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
}

void TimingService::on_time_message(HostTime arrival, const log::TimeMessage& msg) {
  impl_->clock.on_time_message(arrival, msg.reported, static_cast<timing::TimeMessageKind>(msg.kind));
  std::lock_guard lock(impl_->mu);
  ++impl_->messages;
}

void TimingService::run(std::stop_token st) {
  {
    const std::string w = apply_thread_rt(cfg_.rt_priority, cfg_.cpu);
    std::lock_guard lock(impl_->mu);
    impl_->rt_warning = w;
  }
  auto& buf = impl_->scratch;
  // The discipline models the on-time (assert) edge only; with pps_clear_edge the clear edges
  // are fed to it as the on-time edge instead. Both edges are logged as they came.
  while (!st.stop_requested()) {
    std::optional<timing::PpsEdge> edge;
    if (impl_->pps) {
      edge = impl_->pps->wait(Duration::from_ms(100));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (edge) {
      log::PpsEvent ev;
      ev.source_sequence = edge->source_sequence;
      ev.assert_edge = edge->assert_edge ? 1 : 0;
      ev.domain = static_cast<log::ClockDomain>(edge->domain);
      ev.raw_stamp_ns = edge->raw_stamp_ns;
      ev.conversion_uncertainty_ns = edge->conversion_uncertainty.ns();
      buf.clear();
      ev.encode(buf);
      pps_sink_.push(log::RecordType::PpsEvent, edge->t_host, buf);
      timing::PpsEdge used = *edge;
      if (cfg_.pps_clear_edge) used.assert_edge = !edge->assert_edge;
      impl_->clock.on_pps(used);
      std::lock_guard lock(impl_->mu);
      ++impl_->pulses;
      impl_->last_pulse = edge->t_host;
    } else if (impl_->pps && !impl_->pps->last_error().empty()) {
      std::lock_guard lock(impl_->mu);
      if (impl_->last_error != impl_->pps->last_error()) {
        impl_->last_error = impl_->pps->last_error();
        journal().log_limited("pps.error", Priority::Warning, "pps: " + impl_->last_error);
      }
    }
    const HostTime now = host_now();
    if (auto u = impl_->clock.poll(now)) {
      log::ClockModelState m;
      m.state = u->state;
      m.ref_host = u->ref_host;
      m.ref_gps = u->ref_gps;
      m.drift_ppm = u->drift_ppm;
      m.error_bound = u->error_bound;
      m.jitter_rms_ns = u->jitter_rms_ns;
      m.pulses_used = u->pulses_used;
      m.step = u->step ? 1 : 0;
      buf.clear();
      m.encode(buf);
      daemon_sink_.push(log::RecordType::ClockModel, now, buf);
      std::string prev;
      {
        std::lock_guard lock(impl_->mu);
        ++impl_->updates;
        prev = impl_->last_state;
        impl_->last_state = timing::clock_state_name(u->state);
      }
      if (prev != timing::clock_state_name(u->state)) {
        journal().log(Priority::Notice, std::string("clock: ") + (prev.empty() ? "free" : prev) + " -> " +
                                            timing::clock_state_name(u->state));
      }
      if (u->step) journal().log(Priority::Warning, "clock: time step beyond the previous error bound");
    }
  }
}

int64_t TimingService::gps_ns(HostTime t, uint32_t& flags) const {
  const timing::Stamp s = impl_->clock.to_gps(t);
  if (!s.known()) return kUnknownTimeNs;
  if (s.state == timing::ClockState::Coarse) flags |= log::kFlagGpsTimeCoarse;
  if (s.state == timing::ClockState::Holdover) flags |= log::kFlagGpsTimeHoldover;
  return s.gps.ns();
}

std::string TimingService::state_name() const {
  return timing::clock_state_name(impl_->clock.status(host_now()).state);
}

std::string TimingService::rt_warning() const {
  std::lock_guard lock(impl_->mu);
  return impl_->rt_warning;
}

nlohmann::json TimingService::status() const {
  const HostTime now = host_now();
  const timing::ClockStatus cs = impl_->clock.status(now);
  nlohmann::json j;
  j["state"] = timing::clock_state_name(cs.state);
  j["pps_source"] = cfg_.pps;
  j["jitter_ns"] = cs.jitter_rms_ns;
  j["drift_ppm"] = cs.drift_ppm;
  j["drift_sigma_ppm"] = cs.drift_sigma_ppm;
  j["error_bound_ns"] = cs.error_bound_now.ns();
  j["last_pulse_age_s"] = cs.last_pulse_age ? nlohmann::json(cs.last_pulse_age->seconds()) : nlohmann::json(nullptr);
  j["pulses_accepted"] = cs.accepted;
  j["rejected_hard"] = cs.rejected_hard;
  j["rejected_mad"] = cs.rejected_mad;
  j["steps"] = cs.steps;
  j["window_pulses"] = cs.window_pulses;
  j["paired"] = cs.pairing.paired;
  j["pairing_rejected"] = cs.pairing.rejected_total();
  nlohmann::json rej = nlohmann::json::object();
  for (size_t i = 1; i < cs.pairing.rejected.size(); ++i) {
    if (cs.pairing.rejected[i]) rej[timing::pair_reject_name(static_cast<timing::PairReject>(i))] = cs.pairing.rejected[i];
  }
  j["pairing_rejects"] = rej;
  j["pair_delay_mean_ms"] = cs.pairing.delays.mean_ms;
  std::lock_guard lock(impl_->mu);
  j["pulses"] = impl_->pulses;
  j["time_messages"] = impl_->messages;
  j["model_updates"] = impl_->updates;
  if (impl_->pps) {
    const auto& s = impl_->pps->stats();
    j["pps_missed"] = s.missed_edges;
    j["pps_malformed"] = s.malformed;
    j["pps_errors"] = s.errors;
  }
  if (!impl_->last_error.empty()) j["last_error"] = impl_->last_error;
  return j;
}

}  // namespace trolley::daq
