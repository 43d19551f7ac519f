#include "drivers/io/modbus_poll.hpp"
#include "drivers/odometer/odometer.hpp"

#include <algorithm>

namespace trolley::odometer {

namespace {
uint64_t mask_bits(unsigned bits) { return bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << bits) - 1; }
}  // namespace

bool UpCounterUnwrap::update(uint64_t value) {
  const uint64_t m = mask_bits(bits_);
  value &= m;
  if (!started_) {
    started_ = true;
    last_ = value;
    return true;
  }
  const uint64_t step = (value - last_) & m;
  last_ = value;
  if (step > (m >> 1)) return false;  // >= 2^(bits-1): a reset, not counting
  total_ += step;
  return true;
}

void PositionSplitter::update(uint64_t value) {
  const uint64_t m = mask_bits(bits_);
  value &= m;
  if (!started_) {
    started_ = true;
    last_ = value;
    return;
  }
  const uint64_t step = (value - last_) & m;
  last_ = value;
  if (step == 0) return;
  if (step <= (m >> 1)) counts_.forward += step;
  else counts_.backward += (m - step) + 1;  // two's complement magnitude of the negative step
}

std::string validate(const OdometerConfig& c) {
  if (!(c.rate_hz >= 1.0 && c.rate_hz <= 1000.0)) return "rate_hz: must be 1..1000";
  if (c.pulses_per_rev == 0) return "pulses_per_rev: must be > 0";
  if (c.quadrature != 1 && c.quadrature != 2 && c.quadrature != 4) return "quadrature: must be 1, 2 or 4";
  switch (c.backend) {
    case OdometerConfig::Backend::Modbus:
      if (c.function_code != 3 && c.function_code != 4) return "function_code: must be 3 or 4";
      for (uint8_t k : c.counter_index)
        if (k > 60) return "counter_index: must be 0..60";
      if (c.modbus.transport == io::ModbusConfig::Transport::Rtu && c.modbus.device.empty())
        return "modbus.device: empty (RTU)";
      break;
    case OdometerConfig::Backend::Counter:
      if (c.counter_device.empty()) return "counter_device: empty";
      if (c.counter_bits < 8 || c.counter_bits > 64) return "counter_bits: must be 8..64";
      break;
    case OdometerConfig::Backend::Gpio:
      if (c.gpio_chip.empty()) return "gpio_chip: empty";
      break;
  }
  return {};
}

OdometerDriver::OdometerDriver(OdometerConfig config, log::RecordSink& sink)
    : config_(std::move(config)), reporter_(sink) {
  sample_.wheels.resize(2);
  payload_.reserve(64);
}

void OdometerDriver::push_sample(HostTime t, const log::WheelCounts& left, const log::WheelCounts& right) {
  auto oriented = [](log::WheelCounts w, bool invert) {
    if (invert) std::swap(w.forward, w.backward);
    return w;
  };
  sample_.wheels[0] = oriented(left, config_.invert[0]);
  sample_.wheels[1] = oriented(right, config_.invert[1]);
  payload_.clear();
  sample_.encode(payload_);
  reporter_.push(log::RecordType::OdometerSample, t, payload_);
}

void OdometerDriver::run(std::stop_token stop) {
  if (const std::string why = validate(config_); !why.empty()) {
    reporter_.error("config: " + why);
    reporter_.set_state("error");
    return;
  }
  switch (config_.backend) {
    case OdometerConfig::Backend::Modbus:
      run_modbus(stop);
      break;
    case OdometerConfig::Backend::Counter: {
      io::Backoff backoff(config_.backoff);
      while (!stop.stop_requested()) {
        io::CounterDevice dev;
        std::array<io::CounterWatch, 2> watches;
        for (size_t w = 0; w < 2; ++w) {
          watches[w].component_parent = config_.count_id[w];
          watches[w].event = config_.counter_event;
        }
        std::string error;
        if (!dev.open(config_.counter_device, watches, error)) {
          reporter_.disconnected(error, true);
          if (!io::sleep_for(stop, backoff.next())) break;
          continue;
        }
        backoff.reset();
        reporter_.connected(config_.counter_device);
        counter_loop(stop, dev);
      }
      break;
    }
    case OdometerConfig::Backend::Gpio: {
      io::Backoff backoff(config_.backoff);
      while (!stop.stop_requested()) {
        io::GpioLines lines;
        std::vector<bool> lv;
        std::string error;
        if (!lines.open(config_.gpio_chip, config_.gpio_offsets, "trolley-odometer", lv, error)) {
          reporter_.disconnected(error, true);
          if (!io::sleep_for(stop, backoff.next())) break;
          continue;
        }
        backoff.reset();
        reporter_.connected(config_.gpio_chip);
        const std::array<bool, 4> levels{lv[0], lv[1], lv[2], lv[3]};
        gpio_loop(stop, lines, levels);
      }
      break;
    }
  }
  reporter_.set_state("stopped");
}

void OdometerDriver::run_modbus(std::stop_token stop) {
  uint16_t top = 0;
  for (uint8_t k : config_.counter_index) top = std::max<uint16_t>(top, static_cast<uint16_t>(k + 1));
  std::vector<uint16_t> regs(2u * top);
  std::array<UpCounterUnwrap, 4> unwrap{};  // survives reconnects: the module keeps counting
  io::ModbusClient client(config_.modbus);
  io::Backoff backoff(config_.backoff);
  const Duration period = Duration::from_seconds(1.0 / config_.rate_hz);
  HostTime next_tick = host_now();
  while (!stop.stop_requested()) {
    if (const auto ready = io::ensure_connected(client, reporter_, backoff, stop, next_tick);
        ready != io::PollReady::Ready) {
      if (ready == io::PollReady::Stop) return;
      continue;
    }
    if (!io::sleep_until(stop, next_tick)) return;
    const io::ModbusResult res = client.read_registers(config_.function_code, config_.base_address, regs);
    if (res.ok()) {
      backoff.reset();
      bool plausible = true;
      for (size_t i = 0; i < 4; ++i) {
        const size_t a = 2u * config_.counter_index[i];
        if (!unwrap[i].update(combine_words(regs[a], regs[a + 1], config_.word_order))) {
          plausible = false;
          reporter_.error("counter " + std::to_string(config_.counter_index[i]) +
                          " stepped back (module reset?): re-based, counts before kept");
        }
      }
      if (plausible) reporter_.ok();
      const log::WheelCounts left{unwrap[0].total(), unwrap[1].total()};
      const log::WheelCounts right{unwrap[2].total(), unwrap[3].total()};
      push_sample(res.t_request + (res.t_response - res.t_request) / 2, left, right);
    } else if (res.status == io::ModbusStatus::Disconnected) {
      reporter_.disconnected(client.describe() + ": " + res.error);
      client.close();
      if (!io::sleep_for(stop, backoff.next())) return;
      continue;
    } else {
      reporter_.error(std::string(io::modbus_status_name(res.status)) + ": " + res.error,
                      res.status == io::ModbusStatus::Protocol);
    }
    next_tick += period;
    const HostTime now = host_now();
    if (now > next_tick) next_tick += period * ((now - next_tick).ns() / period.ns() + 1);
  }
}

void OdometerDriver::run_counter_fd(std::stop_token stop, int fd) {
  io::CounterDevice dev;
  dev.attach(fd);
  reporter_.connected("counter fd " + std::to_string(fd));
  counter_loop(stop, dev);
  reporter_.set_state("stopped");
}

void OdometerDriver::counter_loop(std::stop_token stop, io::CounterDevice& dev) {
  std::array<PositionSplitter, 2> split{PositionSplitter(config_.counter_bits), PositionSplitter(config_.counter_bits)};
  std::array<io::CounterEvent, 16> events{};
  const Duration period = Duration::from_seconds(1.0 / config_.rate_hz);
  HostTime next_tick = host_now() + period;
  while (!stop.stop_requested()) {
    const HostTime now = host_now();
    if (now >= next_tick) {
      // Counts as of the newest event of each wheel; the device pushes an event per change.
      if (split[0].started() || split[1].started()) push_sample(now, split[0].counts(), split[1].counts());
      next_tick += period;
      if (now > next_tick) next_tick += period * ((now - next_tick).ns() / period.ns() + 1);
      continue;
    }
    const Duration wait = std::min(next_tick - now, Duration::from_ms(50));
    size_t n = 0;
    std::string error;
    const auto st = dev.read(events, n, wait, error);
    if (st == io::CounterDevice::Status::Timeout) continue;
    if (st != io::CounterDevice::Status::Events) {
      reporter_.disconnected("counter: " + error);
      dev.close();
      return;
    }
    for (size_t i = 0; i < n; ++i) {
      const io::CounterEvent& e = events[i];
      if (e.status != 0) {
        reporter_.error("counter event status errno " + std::to_string(e.status));
        continue;
      }
      for (size_t w = 0; w < 2; ++w)
        if (e.watch.component_parent == config_.count_id[w]) split[w].update(e.value);
    }
    reporter_.ok();
  }
}

void OdometerDriver::run_gpio_fds(std::stop_token stop, std::array<int, 4> fds, std::array<bool, 4> initial_levels) {
  io::GpioLines lines;
  lines.attach(fds);
  reporter_.connected("gpio fds");
  gpio_loop(stop, lines, initial_levels);
  reporter_.set_state("stopped");
}

void OdometerDriver::gpio_loop(std::stop_token stop, io::GpioLines& lines, const std::array<bool, 4>& levels) {
  std::array<io::QuadratureDecoder, 2> dec{};
  dec[0].set_levels(levels[0], levels[1]);
  dec[1].set_levels(levels[2], levels[3]);
  std::vector<io::GpioEdge> edges;
  edges.reserve(4 * 16);
  uint64_t missed_reported = 0;
  const Duration period = Duration::from_seconds(1.0 / config_.rate_hz);
  HostTime next_tick = host_now() + period;
  while (!stop.stop_requested()) {
    const HostTime now = host_now();
    const Duration wait = now >= next_tick ? Duration{} : std::min(next_tick - now, Duration::from_ms(50));
    std::string error;
    const auto st = lines.read(edges, wait, error);
    if (st == io::GpioLines::Status::Error) {
      reporter_.disconnected("gpio: " + error);
      lines.close();
      return;
    }
    for (const io::GpioEdge& e : edges) dec[e.line / 2u].edge(e.line % 2, e.rising);
    const uint64_t missed = dec[0].missed() + dec[1].missed();
    if (missed > missed_reported) {
      reporter_.error("quadrature: " + std::to_string(missed - missed_reported) +
                      " missed edge(s) (edge rate above the GPIO event limit?)");
      missed_reported = missed;
    }
    // Sample when nothing more is pending (st == Timeout), so the counts include every edge up
    // to the tick; under a continuous edge flood at the latest a quarter period late.
    const HostTime t_now = host_now();
    if (t_now >= next_tick && (st == io::GpioLines::Status::Timeout || t_now - next_tick > period / 4)) {
      push_sample(host_now(), {dec[0].forward(), dec[0].backward()}, {dec[1].forward(), dec[1].backward()});
      next_tick += period;
      const HostTime t = host_now();
      if (t > next_tick) next_tick += period * ((t - next_tick).ns() / period.ns() + 1);
    }
  }
}

}  // namespace trolley::odometer
