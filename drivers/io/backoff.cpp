#include "drivers/io/backoff.hpp"

#include <cerrno>
#include <ctime>

namespace trolley::io {

Duration Backoff::next() {
  const Duration d = next_;
  ++failures_;
  const double grown = static_cast<double>(next_.ns()) * (config_.factor < 1.0 ? 1.0 : config_.factor);
  next_ = grown >= static_cast<double>(config_.max.ns()) ? config_.max
                                                          : Duration::from_ns(static_cast<int64_t>(grown));
  return d < config_.max ? d : config_.max;
}

bool sleep_until(std::stop_token stop, HostTime deadline) {
  constexpr Duration kSlice = Duration::from_ms(50);
  for (;;) {
    if (stop.stop_requested()) return false;
    const HostTime now = host_now();
    if (now >= deadline) return true;
    const HostTime until = (deadline - now) > kSlice ? now + kSlice : deadline;
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(until.ns() / 1000000000);
    ts.tv_nsec = static_cast<long>(until.ns() % 1000000000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }
}

bool sleep_for(std::stop_token stop, Duration d) { return sleep_until(stop, host_now() + d); }

StreamEvent ReconnectingStream::next(std::stop_token stop, std::span<std::byte> buf, Duration timeout) {
  StreamEvent ev;
  if (!stream_.is_open()) {
    if (!sleep_until(stop, retry_at_)) {
      ev.kind = StreamEvent::Kind::Stopped;
      return ev;
    }
    std::string error;
    if (!stream_.open(error)) {
      ++open_failures_;
      retry_at_ = host_now() + backoff_.next();
      ev.kind = StreamEvent::Kind::OpenFailed;
      ev.text = stream_.describe() + ": " + error;
      return ev;
    }
    if (opened_once_) ++reconnects_;
    opened_once_ = true;
    seen_data_ = false;
    ev.kind = StreamEvent::Kind::Connected;
    ev.text = stream_.describe();
    return ev;
  }
  if (stop.stop_requested()) {
    ev.kind = StreamEvent::Kind::Stopped;
    return ev;
  }
  ev.read = stream_.read(buf, timeout);
  switch (ev.read.status) {
    case ReadResult::Status::Data:
      if (!seen_data_) {
        seen_data_ = true;
        backoff_.reset();
      }
      ev.kind = StreamEvent::Kind::Data;
      return ev;
    case ReadResult::Status::Timeout:
      ev.kind = StreamEvent::Kind::Timeout;
      return ev;
    case ReadResult::Status::Closed:
    case ReadResult::Status::Error:
      break;
  }
  stream_.close();
  ++disconnects_;
  retry_at_ = host_now() + backoff_.next();
  ev.kind = StreamEvent::Kind::Disconnected;
  ev.text = stream_.describe() + ": " + (ev.read.error.empty() ? "closed" : ev.read.error);
  return ev;
}

}  // namespace trolley::io
