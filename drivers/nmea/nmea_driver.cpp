#include "drivers/nmea/nmea_driver.hpp"

#include <string>

namespace trolley::nmea {

NmeaDriver::NmeaDriver(io::ByteStream& stream, log::RecordSink& sink, NmeaDriverConfig config)
    : stream_(stream),
      config_(std::move(config)),
      reporter_(sink),
      framer_(config_.char_time),
      epochs_(EpochAssembler::Config{config_.gps_source, config_.reference}) {
  buf_.resize(4096);
  scratch_.reserve(256);
}

void NmeaDriver::run(std::stop_token stop) {
  io::ReconnectingStream rs(stream_, config_.backoff);
  for (;;) {
    io::StreamEvent ev = rs.next(stop, buf_, config_.read_timeout);
    using K = io::StreamEvent::Kind;
    switch (ev.kind) {
      case K::Data: on_data(ev.read); break;
      case K::Timeout: flush_epoch(); break;
      case K::Connected:
        framer_.reset();
        reporter_.connected(ev.text);
        break;
      case K::Disconnected:
        flush_epoch();
        framer_.reset();  // the rest of a sentence in progress will never come
        reporter_.disconnected(ev.text);
        break;
      case K::OpenFailed: reporter_.disconnected(ev.text, true); break;
      case K::Stopped: break;
    }
    if (ev.kind == K::Stopped || stop.stop_requested()) break;
  }
  flush_epoch();
  if (stream_.is_open()) stream_.close();
  reporter_.set_state("stopped");
}

void NmeaDriver::on_data(const io::ReadResult& r) {
  const std::span<const std::byte> data(buf_.data(), r.bytes);
  reporter_.add_bytes(r.bytes);
  reporter_.push(log::RecordType::RawBytes, r.first_byte_time, data);
  framer_.feed(r.first_byte_time, data, [this](const Frame& f, HostTime arrival) { on_frame(f, arrival); });
  std::lock_guard lock(mutex_);
  counters_ = framer_.framer().counters();
}

void NmeaDriver::on_frame(const Frame& f, HostTime arrival) {
  if (!f.trusted()) {
    reporter_.error(std::string("nmea: ") + std::string(frame_status_name(f.status)) + ": " +
                        std::string(f.text.substr(0, 24)),
                    true);
    return;
  }
  const Decoded d = decode(f.text);
  if (!d.ok()) {
    reporter_.error(std::string("nmea: ") + std::string(d.type) + " field " + std::to_string(d.field) + ": " +
                        d.reason,
                    true);
    return;
  }
  reporter_.ok();
  if (!d.supported()) return;
  if (const auto tm = epochs_.time_message(d.message)) {
    scratch_.clear();
    tm->encode(scratch_);
    reporter_.push(log::RecordType::TimeMessage, arrival, scratch_);
  }
  if (epochs_.add(d.message, arrival)) push_fix();
}

void NmeaDriver::push_fix() {
  const log::GpsFix& fix = epochs_.fix();
  const HostTime t = epochs_.fix_host_time();
  scratch_.clear();
  fix.encode(scratch_);
  reporter_.push(log::RecordType::GpsFix, t, scratch_);
  {
    std::lock_guard lock(mutex_);
    latest_ = std::make_pair(fix, t);
  }
  if (config_.on_fix) config_.on_fix(fix, t);
}

void NmeaDriver::flush_epoch() {
  if (epochs_.flush()) push_fix();
}

std::optional<std::pair<log::GpsFix, HostTime>> NmeaDriver::latest_fix() const {
  std::lock_guard lock(mutex_);
  return latest_;
}

FramerCounters NmeaDriver::framer_counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

}  // namespace trolley::nmea
