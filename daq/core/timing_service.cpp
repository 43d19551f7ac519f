#include "daq/core/timing_service.hpp"

#include <vector>

#include "daq/core/journal.hpp"
#include "daq/core/system.hpp"
#include "timing/pps.hpp"
#include "timing/pps_gpio.hpp"
#include "timing/pps_kernel.hpp"
#include "timing/pps_socket.hpp"

namespace trolley::daq {

struct TimingService::Impl {
  std::unique_ptr<timing::PpsSource> pps;
  mutable std::mutex mu;                 // guards the queue and the status snapshot
  std::deque<std::pair<HostTime, log::TimeMessage>> messages;
  uint64_t messages_dropped = 0;
  std::string rt_warning;
  uint64_t pulses = 0;
  HostTime last_pulse;
  std::string last_error;
  std::vector<std::byte> scratch;
};

TimingService::TimingService(const TimingConfig& cfg, ProxySink& pps_sink, ProxySink& daemon_sink)
    : cfg_(cfg), pps_sink_(pps_sink), daemon_sink_(daemon_sink), impl_(std::make_unique<Impl>()) {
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
  std::lock_guard lock(impl_->mu);
  // 1 Hz per receiver; a thread that stalls for a minute must not grow memory without bound.
  if (impl_->messages.size() >= 64) {
    impl_->messages.pop_front();
    ++impl_->messages_dropped;
  }
  impl_->messages.emplace_back(arrival, msg);
}

void TimingService::run(std::stop_token st) {
  {
    const std::string w = apply_thread_rt(cfg_.rt_priority, cfg_.cpu);
    std::lock_guard lock(impl_->mu);
    impl_->rt_warning = w;
  }
  std::vector<std::pair<HostTime, log::TimeMessage>> batch;
  batch.reserve(64);
  auto& buf = impl_->scratch;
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
    batch.clear();
    {
      std::lock_guard lock(impl_->mu);
      while (!impl_->messages.empty()) {
        batch.push_back(impl_->messages.front());
        impl_->messages.pop_front();
      }
    }
    (void)daemon_sink_;
  }
}

int64_t TimingService::gps_ns(HostTime, uint32_t&) const { return kUnknownTimeNs; }

std::string TimingService::state_name() const { return "free"; }

std::string TimingService::rt_warning() const {
  std::lock_guard lock(impl_->mu);
  return impl_->rt_warning;
}

nlohmann::json TimingService::status() const {
  std::lock_guard lock(impl_->mu);
  nlohmann::json j;
  j["state"] = "free";
  j["pps_source"] = cfg_.pps;
  j["pulses"] = impl_->pulses;
  j["last_pulse_age_s"] = impl_->pulses ? nlohmann::json((host_now() - impl_->last_pulse).seconds()) : nlohmann::json(nullptr);
  j["time_messages_dropped"] = impl_->messages_dropped;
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
