#include <time.h>

#include "timing/time.hpp"

namespace trolley {
namespace {
int64_t read_clock(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
}  // namespace
HostTime host_now() { return HostTime::from_ns(read_clock(CLOCK_MONOTONIC)); }
UnixTime unix_now() { return UnixTime::from_ns(read_clock(CLOCK_REALTIME)); }
}  // namespace trolley
