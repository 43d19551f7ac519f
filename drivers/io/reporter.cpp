#include "drivers/io/reporter.hpp"

namespace trolley::io {

void DeviceReporter::emit_locked(log::DeviceState state, const std::string& text) {
  log::DeviceStatus ds;
  ds.state = state;
  ds.error_count = static_cast<uint32_t>(status_.errors);
  ds.text = text;
  scratch_.clear();
  ds.encode(scratch_);
  const HostTime now = host_now();
  if (sink_.push(log::RecordType::DeviceStatus, now, scratch_)) {
    ++status_.records;
    status_.last_record = now;
  }
}

void DeviceReporter::connected(const std::string& text) {
  std::lock_guard lock(mutex_);
  if (status_.state == "disconnected" || status_.state == "error") ++status_.reconnects;
  status_.state = "connected";
  failing_ = false;
  have_error_record_ = false;
  emit_locked(log::DeviceState::Connected, text);
}

void DeviceReporter::disconnected(const std::string& text, bool open_failure) {
  std::lock_guard lock(mutex_);
  ++status_.errors;
  status_.last_error = text;
  const HostTime now = host_now();
  const bool was_connected = status_.state != "disconnected";
  status_.state = "disconnected";
  if (open_failure && !was_connected && have_error_record_ && now - last_error_record_ < min_interval_) return;
  have_error_record_ = true;
  last_error_record_ = now;
  emit_locked(log::DeviceState::Disconnected, text);
}

void DeviceReporter::error(const std::string& text, bool decode_error) {
  std::lock_guard lock(mutex_);
  ++status_.errors;
  if (decode_error) ++status_.decode_errors;
  status_.last_error = text;
  const HostTime now = host_now();
  const bool first = !failing_;
  failing_ = true;
  if (status_.state == "connected") status_.state = "error";
  const std::string kind = text.substr(0, text.find(':'));
  if (!first && have_error_record_ && kind == last_error_kind_ && now - last_error_record_ < min_interval_) return;
  have_error_record_ = true;
  last_error_record_ = now;
  last_error_kind_ = kind;
  emit_locked(log::DeviceState::Error, text);
}

void DeviceReporter::ok() {
  std::lock_guard lock(mutex_);
  if (!failing_) return;
  failing_ = false;
  status_.state = "connected";
  emit_locked(log::DeviceState::Connected, "recovered after " + std::to_string(status_.errors) + " errors");
}

bool DeviceReporter::push(log::RecordType type, HostTime t, std::span<const std::byte> payload, uint32_t flags) {
  const bool pushed = sink_.push(type, t, payload, flags);
  std::lock_guard lock(mutex_);
  if (pushed) {
    ++status_.records;
    status_.last_record = t;
  }
  return pushed;
}

void DeviceReporter::add_bytes(uint64_t n) {
  std::lock_guard lock(mutex_);
  status_.bytes += n;
}

void DeviceReporter::set_state(const std::string& state) {
  std::lock_guard lock(mutex_);
  status_.state = state;
}

drivers::DriverStatus DeviceReporter::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

uint32_t DeviceReporter::error_count() const {
  std::lock_guard lock(mutex_);
  return static_cast<uint32_t>(status_.errors);
}

bool report_stream_event(const StreamEvent& ev, DeviceReporter& reporter) {
  switch (ev.kind) {
    case StreamEvent::Kind::Connected: reporter.connected(ev.text); return false;
    case StreamEvent::Kind::Disconnected: reporter.disconnected(ev.text); return false;
    case StreamEvent::Kind::OpenFailed: reporter.disconnected(ev.text, true); return false;
    case StreamEvent::Kind::Data:
      reporter.add_bytes(ev.read.bytes);
      reporter.ok();
      return true;
    case StreamEvent::Kind::Timeout:
    case StreamEvent::Kind::Stopped: return false;
  }
  return false;
}

}  // namespace trolley::io
