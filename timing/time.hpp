#pragma once
// Time in integer nanoseconds, one distinct type per clock so that clocks never mix by accident.
//
//   Duration   a signed span of time.
//   HostTime   the host's CLOCK_MONOTONIC (ns since an arbitrary boot-time origin).
//   UnixTime   the host's CLOCK_REALTIME (ns since 1970-01-01 UTC, POSIX: leap seconds not counted).
//              Kernel PPS, SocketCAN and Aravis stamps arrive in this domain; convert explicitly.
//   GpsTime    GPS system time: ns since 1980-01-06 00:00:00 GPS, continuous, no leap seconds.
//
// Arithmetic is only defined where it means something: T - T = Duration, T ± Duration = T.
// There is no implicit conversion from or to integers or between clocks; `.ns()` exposes the
// count where a codec or a file format needs it, `from_ns()` builds one from a count.
#include <compare>
#include <cstdint>
#include <limits>

namespace trolley {

/// A signed span of time in nanoseconds.
class Duration {
 public:
  constexpr Duration() = default;
  static constexpr Duration from_ns(int64_t ns) { return Duration(ns); }
  static constexpr Duration from_us(int64_t us) { return Duration(us * 1000); }
  static constexpr Duration from_ms(int64_t ms) { return Duration(ms * 1000000); }
  static constexpr Duration from_s(int64_t s) { return Duration(s * 1000000000); }
  /// Rounds to the nearest nanosecond. For configuration values and model output only.
  static constexpr Duration from_seconds(double s) {
    const double ns = s * 1e9;
    return Duration(static_cast<int64_t>(ns < 0 ? ns - 0.5 : ns + 0.5));
  }
  constexpr int64_t ns() const { return ns_; }
  constexpr double seconds() const { return static_cast<double>(ns_) * 1e-9; }
  constexpr auto operator<=>(const Duration&) const = default;
  constexpr Duration operator+(Duration o) const { return Duration(ns_ + o.ns_); }
  constexpr Duration operator-(Duration o) const { return Duration(ns_ - o.ns_); }
  constexpr Duration operator-() const { return Duration(-ns_); }
  constexpr Duration operator*(int64_t k) const { return Duration(ns_ * k); }
  constexpr Duration operator/(int64_t k) const { return Duration(ns_ / k); }
  constexpr Duration& operator+=(Duration o) { ns_ += o.ns_; return *this; }
  constexpr Duration& operator-=(Duration o) { ns_ -= o.ns_; return *this; }

 private:
  constexpr explicit Duration(int64_t ns) : ns_(ns) {}
  int64_t ns_ = 0;
};

namespace detail {
/// A point on one clock; Tag makes each clock a distinct type.
template <class Tag>
class TimePoint {
 public:
  constexpr TimePoint() = default;
  static constexpr TimePoint from_ns(int64_t ns) { return TimePoint(ns); }
  constexpr int64_t ns() const { return ns_; }
  /// Seconds as double, for output and plotting only (loses ns resolution beyond ~100 days).
  constexpr double seconds() const { return static_cast<double>(ns_) * 1e-9; }
  constexpr auto operator<=>(const TimePoint&) const = default;
  constexpr TimePoint operator+(Duration d) const { return TimePoint(ns_ + d.ns()); }
  constexpr TimePoint operator-(Duration d) const { return TimePoint(ns_ - d.ns()); }
  constexpr Duration operator-(TimePoint o) const { return Duration::from_ns(ns_ - o.ns_); }
  constexpr TimePoint& operator+=(Duration d) { ns_ += d.ns(); return *this; }
  constexpr TimePoint& operator-=(Duration d) { ns_ -= d.ns(); return *this; }

 private:
  constexpr explicit TimePoint(int64_t ns) : ns_(ns) {}
  int64_t ns_ = 0;
};
struct HostClockTag {};
struct UnixClockTag {};
struct GpsClockTag {};
}  // namespace detail

/// CLOCK_MONOTONIC of the host, ns.
using HostTime = detail::TimePoint<detail::HostClockTag>;
/// CLOCK_REALTIME of the host, ns since 1970-01-01 (POSIX time, leap seconds not counted).
using UnixTime = detail::TimePoint<detail::UnixClockTag>;
/// GPS system time, ns since 1980-01-06 00:00:00 GPS (no leap seconds).
using GpsTime = detail::TimePoint<detail::GpsClockTag>;

/// Raw value of a GPS time field in logs and wire formats meaning "not known".
inline constexpr int64_t kUnknownTimeNs = std::numeric_limits<int64_t>::min();

/// Reads CLOCK_MONOTONIC.
HostTime host_now();
/// Reads CLOCK_REALTIME.
UnixTime unix_now();

}  // namespace trolley
