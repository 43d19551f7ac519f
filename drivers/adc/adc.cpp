#include "drivers/io/modbus_poll.hpp"
#include "drivers/adc/adc.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

namespace trolley::adc {

double ModbusChannel::volts(int32_t raw) const {
  return volts_min + static_cast<double>(raw - raw_min) * (volts_max - volts_min) /
                         static_cast<double>(raw_max - raw_min);
}

std::vector<ModbusChannel> default_channels() {
  static const char* const kNames[] = {"incl_cross", "incl_long",     "gauge_left", "gauge_right",
                                       "pt100_box",  "pt100_ambient", "ref_4v8",    "ground"};
  std::vector<ModbusChannel> out;
  for (uint16_t i = 0; i < 8; ++i) {
    ModbusChannel c;
    c.name = kNames[i];
    c.address = i;
    out.push_back(c);
  }
  return out;
}

std::vector<ModbusRead> plan_reads(const std::vector<ModbusChannel>& channels, uint16_t max_gap) {
  std::vector<size_t> order(channels.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (channels[a].function_code != channels[b].function_code) return channels[a].function_code < channels[b].function_code;
    return channels[a].address < channels[b].address;
  });
  std::vector<ModbusRead> reads;
  for (size_t idx : order) {
    const ModbusChannel& c = channels[idx];
    ModbusRead* r = reads.empty() ? nullptr : &reads.back();
    const bool joins = r != nullptr && r->function_code == c.function_code &&
                       c.address >= r->address + r->count - 1u &&  // duplicates share the register
                       c.address <= r->address + r->count + max_gap &&
                       c.address - r->address + 1u <= 125u;
    if (!joins) {
      reads.push_back(ModbusRead{c.function_code, c.address, 0, {}});
      r = &reads.back();
    }
    const uint16_t k = static_cast<uint16_t>(c.address - r->address);
    if (k >= r->count) {
      r->count = static_cast<uint16_t>(k + 1);
      r->channel_of.resize(r->count, -1);
    }
    if (r->channel_of[k] < 0) {
      r->channel_of[k] = static_cast<int>(idx);
    } else {
      // Two channels on one register: keep a second request entry so both get the value.
      reads.push_back(ModbusRead{c.function_code, c.address, 1, {static_cast<int>(idx)}});
    }
  }
  return reads;
}

std::string validate(const AdcConfig& c) {
  if (!(c.rate_hz >= 5.0 && c.rate_hz <= 1000.0)) return "rate_hz: must be 5..1000";
  if (c.backend == AdcConfig::Backend::Modbus) {
    if (c.channels.empty()) return "channels: at least one channel";
    for (size_t i = 0; i < c.channels.size(); ++i) {
      const ModbusChannel& ch = c.channels[i];
      const std::string key = "channels[" + std::to_string(i) + "].";
      if (ch.function_code != 3 && ch.function_code != 4) return key + "function_code: must be 3 or 4";
      if (ch.raw_max == ch.raw_min) return key + "raw_max: must differ from raw_min";
    }
    if (c.modbus.transport == io::ModbusConfig::Transport::Rtu && c.modbus.device.empty())
      return "modbus.device: empty (RTU)";
  } else if (c.iio.channels.empty()) {
    return "iio.channels: at least one channel";
  }
  return {};
}

AdcDriver::AdcDriver(AdcConfig config, log::RecordSink& sink) : config_(std::move(config)), reporter_(sink) {
  const size_t n = config_.backend == AdcConfig::Backend::Modbus ? config_.channels.size() : config_.iio.channels.size();
  frame_.raw.assign(n, 0);
  frame_.volts.assign(n, 0.0);
  payload_.reserve(64 + n * 12);
}

void AdcDriver::push_frame(HostTime t, Duration scan_duration) {
  frame_.scan_duration = scan_duration;
  payload_.clear();
  frame_.encode(payload_);
  reporter_.push(log::RecordType::AdcFrame, t, payload_);
}

void AdcDriver::run(std::stop_token stop) {
  if (const std::string why = validate(config_); !why.empty()) {
    reporter_.error("config: " + why);
    reporter_.set_state("error");
    return;
  }
  if (config_.backend == AdcConfig::Backend::Modbus) run_modbus(stop);
  else run_iio(stop);
  reporter_.set_state("stopped");
}

void AdcDriver::run_modbus(std::stop_token stop) {
  const std::vector<ModbusRead> reads = plan_reads(config_.channels);
  size_t max_count = 0;
  for (const auto& r : reads) max_count = std::max<size_t>(max_count, r.count);
  std::vector<uint16_t> regs(max_count);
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
    HostTime t_first{}, t_last{};
    bool good = true;
    for (size_t i = 0; i < reads.size() && good; ++i) {
      const ModbusRead& rd = reads[i];
      const io::ModbusResult res = client.read_registers(rd.function_code, rd.address, std::span(regs.data(), rd.count));
      if (i == 0) t_first = res.t_request;
      t_last = res.t_response;
      if (!res.ok()) {
        good = false;
        if (res.status == io::ModbusStatus::Disconnected) {
          reporter_.disconnected(client.describe() + ": " + res.error);
          client.close();
        } else {
          reporter_.error(std::string(io::modbus_status_name(res.status)) + ": " + res.error,
                          res.status == io::ModbusStatus::Protocol);
        }
        break;
      }
      for (size_t k = 0; k < rd.count; ++k) {
        const int ch = rd.channel_of[k];
        if (ch < 0) continue;
        const ModbusChannel& c = config_.channels[static_cast<size_t>(ch)];
        frame_.raw[static_cast<size_t>(ch)] = register_counts(regs[k], c.is_signed);
        frame_.volts[static_cast<size_t>(ch)] = c.volts(frame_.raw[static_cast<size_t>(ch)]);
      }
    }
    if (good) {
      backoff.reset();
      reporter_.ok();
      const Duration span = t_last - t_first;
      push_frame(t_first + span / 2, span);
    } else if (!client.is_connected()) {
      if (!io::sleep_for(stop, backoff.next())) return;
      continue;
    }
    next_tick += period;
    const HostTime now = host_now();
    if (now > next_tick) {  // overrun: skip the ticks that already passed, keep the phase
      const int64_t missed = (now - next_tick).ns() / period.ns() + 1;
      overruns_ += static_cast<uint64_t>(missed);
      next_tick += period * missed;
    }
  }
}

void AdcDriver::run_iio(std::stop_token stop) {
  io::IioBuffer buffer;
  io::Backoff backoff(config_.backoff);
  const Duration period = Duration::from_seconds(1.0 / config_.rate_hz);
  std::vector<std::byte> buf;
  std::vector<int> map;
  HostTime last_scan = host_now(), last_stall_report;
  while (!stop.stop_requested()) {
    if (!buffer.is_open()) {
      std::string error;
      if (config_.iio.manage_buffer) {
        std::ofstream f(config_.iio.sysfs_dir + "/sampling_frequency");
        if (f) f << config_.rate_hz << '\n';
      }
      if (!buffer.open(config_.iio, error)) {
        reporter_.disconnected(error, true);
        if (!io::sleep_for(stop, backoff.next())) return;
        continue;
      }
      map.clear();
      for (const std::string& name : config_.iio.channels) map.push_back(buffer.layout().find(name));
      buf.assign(buffer.layout().scan_bytes * 64, std::byte{0});
      reporter_.connected(config_.iio.device + " (" + std::to_string(buffer.layout().scan_bytes) + " B/scan)");
      last_scan = host_now();
    }
    size_t scans = 0;
    HostTime t_read;
    std::string error;
    const auto st = buffer.read(buf, scans, t_read, Duration::from_ms(100), error);
    if (st == io::IioBuffer::Status::Timeout) {
      // A buffered converter delivers continuously: silence beyond max(1 s, 10 periods) means a
      // stopped trigger or a wedged device. Counted and reported (rate-limited), reading goes on.
      const Duration silent = host_now() - last_scan;
      if (silent > std::max(Duration::from_s(1), period * 10) && host_now() - last_stall_report > Duration::from_s(1)) {
        reporter_.error("stall: no scans for " + std::to_string(silent.ns() / 1000000) + " ms");
        last_stall_report = host_now();
      }
      continue;
    }
    if (st != io::IioBuffer::Status::Scans) {
      reporter_.disconnected(config_.iio.device + ": " + error);
      buffer.close();
      if (!io::sleep_for(stop, backoff.next())) return;
      continue;
    }
    backoff.reset();
    last_scan = t_read;
    reporter_.ok();
    const io::IioScanLayout& layout = buffer.layout();
    const size_t sb = layout.scan_bytes;
    for (size_t s = 0; s < scans; ++s) {
      const std::span<const std::byte> scan(buf.data() + s * sb, sb);
      for (size_t i = 0; i < map.size(); ++i) {
        const io::IioChannel& ch = layout.channels[static_cast<size_t>(map[i])];
        const int64_t v = io::extract_sample(ch, scan);
        frame_.raw[i] = static_cast<int32_t>(v);
        frame_.volts[i] = (static_cast<double>(v) + ch.offset) * ch.scale / 1000.0;
      }
      // Kernel timestamp (set to CLOCK_MONOTONIC) when enabled, else back-dated from the read:
      // the last scan of the read is the newest, earlier ones one period each before it.
      HostTime t = t_read - period * static_cast<int64_t>(scans - 1 - s);
      if (layout.timestamp_channel >= 0)
        t = HostTime::from_ns(io::extract_sample(layout.channels[static_cast<size_t>(layout.timestamp_channel)], scan));
      // All channels of one IIO scan are taken on one trigger; their spread is not reported by
      // the kernel: scan_duration 0 means "one trigger instant".
      push_frame(t, Duration{});
    }
  }
}

}  // namespace trolley::adc
