#include "drivers/io/counter.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#if __has_include(<linux/counter.h>)
#include <linux/counter.h>
#define TROLLEY_HAVE_LINUX_COUNTER 1
static_assert(sizeof(struct counter_event) == trolley::io::kCounterEventSize);
static_assert(offsetof(struct counter_event, value) == 8);
static_assert(offsetof(struct counter_event, watch) == 16);
static_assert(offsetof(struct counter_event, status) == 22);
#endif

#include "drivers/io/fd_read.hpp"

namespace trolley::io {

size_t decode_counter_events(std::span<const std::byte> in, std::span<CounterEvent> out, size_t& consumed) {
  size_t n = 0;
  consumed = 0;
  while (n < out.size() && in.size() - consumed >= kCounterEventSize) {
    const std::byte* p = in.data() + consumed;
    uint64_t ts = 0, value = 0;
    std::memcpy(&ts, p, 8);
    std::memcpy(&value, p + 8, 8);
    CounterEvent& e = out[n++];
    e.timestamp = HostTime::from_ns(static_cast<int64_t>(ts));
    e.value = value;
    e.watch.component_type = static_cast<uint8_t>(p[16]);
    e.watch.component_scope = static_cast<uint8_t>(p[17]);
    e.watch.component_parent = static_cast<uint8_t>(p[18]);
    e.watch.component_id = static_cast<uint8_t>(p[19]);
    e.watch.event = static_cast<uint8_t>(p[20]);
    e.watch.channel = static_cast<uint8_t>(p[21]);
    e.status = static_cast<uint8_t>(p[22]);
    consumed += kCounterEventSize;
  }
  return n;
}

void encode_counter_event(const CounterEvent& ev, std::span<std::byte, kCounterEventSize> out) {
  std::memset(out.data(), 0, out.size());
  const uint64_t ts = static_cast<uint64_t>(ev.timestamp.ns());
  std::memcpy(out.data(), &ts, 8);
  std::memcpy(out.data() + 8, &ev.value, 8);
  out[16] = std::byte{ev.watch.component_type};
  out[17] = std::byte{ev.watch.component_scope};
  out[18] = std::byte{ev.watch.component_parent};
  out[19] = std::byte{ev.watch.component_id};
  out[20] = std::byte{ev.watch.event};
  out[21] = std::byte{ev.watch.channel};
  out[22] = std::byte{ev.status};
}

CounterDevice::~CounterDevice() { close(); }

bool CounterDevice::open(const std::string& path, std::span<const CounterWatch> watches, std::string& error) {
  close();
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    error = detail::errno_text(("open " + path).c_str(), errno);
    return false;
  }
#ifdef TROLLEY_HAVE_LINUX_COUNTER
  for (const CounterWatch& w : watches) {
    counter_watch kw{};
    kw.component.type = w.component_type;
    kw.component.scope = w.component_scope;
    kw.component.parent = w.component_parent;
    kw.component.id = w.component_id;
    kw.event = w.event;
    kw.channel = w.channel;
    if (::ioctl(fd, COUNTER_ADD_WATCH_IOCTL, &kw) != 0) {
      error = detail::errno_text("COUNTER_ADD_WATCH_IOCTL", errno);
      ::close(fd);
      return false;
    }
  }
  if (::ioctl(fd, COUNTER_ENABLE_EVENTS_IOCTL) != 0) {
    error = detail::errno_text("COUNTER_ENABLE_EVENTS_IOCTL", errno);
    ::close(fd);
    return false;
  }
#else
  (void)watches;
  error = "counter chardev: <linux/counter.h> not available at build time";
  ::close(fd);
  return false;
#endif
  fd_ = fd;
  pending_len_ = 0;
  return true;
}

void CounterDevice::attach(int fd) {
  close();
  fd_ = fd;
  pending_len_ = 0;
}

void CounterDevice::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  pending_len_ = 0;
}

CounterDevice::Status CounterDevice::read(std::span<CounterEvent> out, size_t& n, Duration timeout, std::string& error) {
  n = 0;
  if (fd_ < 0) {
    error = "not open";
    return Status::Closed;
  }
  size_t consumed = 0;
  if (pending_len_ >= kCounterEventSize) {  // left over from a call with a small `out`
    n = decode_counter_events(std::span<const std::byte>(pending_, pending_len_), out, consumed);
    std::memmove(pending_, pending_ + consumed, pending_len_ - consumed);
    pending_len_ -= consumed;
    return Status::Events;
  }
  std::span<std::byte> room(pending_ + pending_len_, sizeof pending_ - pending_len_);
  const ReadResult r = detail::poll_read(fd_, room, timeout, Duration{});
  switch (r.status) {
    case ReadResult::Status::Timeout: return Status::Timeout;
    case ReadResult::Status::Closed: error = r.error; return Status::Closed;
    case ReadResult::Status::Error: error = r.error; return Status::Error;
    case ReadResult::Status::Data: break;
  }
  pending_len_ += r.bytes;
  n = decode_counter_events(std::span<const std::byte>(pending_, pending_len_), out, consumed);
  std::memmove(pending_, pending_ + consumed, pending_len_ - consumed);
  pending_len_ -= consumed;
  return n > 0 ? Status::Events : Status::Timeout;
}

}  // namespace trolley::io
