#pragma once
// Linux counter character device (/dev/counterN, linux/counter.h, kernel >= 5.16): watches are
// queued with COUNTER_ADD_WATCH_IOCTL and events are read as `struct counter_event` records:
//
//   offset 0  u64 timestamp   ns, CLOCK_MONOTONIC (ktime_get_ns() in counter_push_event)
//   offset 8  u64 value       value of the watched component (e.g. the count)
//   offset 16 u8  component.type, 17 u8 component.scope, 18 u8 component.parent, 19 u8 component.id
//   offset 20 u8  watch.event, 21 u8 watch.channel
//   offset 22 u8  status      0 or a positive errno from reading the component
//   offset 23     padding;    sizeof = 24 (the u64s are __aligned_u64)
//
// Integers are in host byte order. decode_counter_events() is the pure codec (no Linux headers);
// CounterDevice binds it to a file descriptor, which the tests replace with a pipe.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "timing/time.hpp"

namespace trolley::io {

inline constexpr size_t kCounterEventSize = 24;

/// linux/counter.h enum values, repeated so that the codec needs no kernel header.
namespace counter_abi {
inline constexpr uint8_t kComponentCount = 2;      ///< COUNTER_COMPONENT_COUNT
inline constexpr uint8_t kScopeCount = 2;          ///< COUNTER_SCOPE_COUNT
inline constexpr uint8_t kEventOverflowUnderflow = 2;
inline constexpr uint8_t kEventThreshold = 3;
inline constexpr uint8_t kEventIndex = 4;
inline constexpr uint8_t kEventChangeOfState = 5;
inline constexpr uint8_t kEventCapture = 6;
}  // namespace counter_abi

struct CounterWatch {
  uint8_t component_type = counter_abi::kComponentCount;
  uint8_t component_scope = counter_abi::kScopeCount;
  uint8_t component_parent = 0;   ///< count id (countN)
  uint8_t component_id = 0;
  uint8_t event = counter_abi::kEventChangeOfState;
  uint8_t channel = 0;
};

struct CounterEvent {
  HostTime timestamp;             ///< kernel CLOCK_MONOTONIC
  uint64_t value = 0;
  CounterWatch watch;
  uint8_t status = 0;             ///< errno from the kernel reading the component, 0 = ok
};

/// Decodes as many whole 24-byte events from `in` as fit into `out`; `consumed` = bytes used
/// (a multiple of 24; a partial event at the end is left for the next call). Returns the count.
size_t decode_counter_events(std::span<const std::byte> in, std::span<CounterEvent> out, size_t& consumed);
/// Encodes one event in the kernel layout (for tests and the simulator).
void encode_counter_event(const CounterEvent& ev, std::span<std::byte, kCounterEventSize> out);

/// A counter chardev (or any fd carrying its event layout).
class CounterDevice {
 public:
  CounterDevice() = default;
  ~CounterDevice();
  CounterDevice(const CounterDevice&) = delete;
  CounterDevice& operator=(const CounterDevice&) = delete;

  /// Opens `path`, queues `watches` and enables events. False with `error` on failure.
  bool open(const std::string& path, std::span<const CounterWatch> watches, std::string& error);
  /// Takes ownership of an fd that already delivers events (test seam: a pipe).
  void attach(int fd);
  void close();
  bool is_open() const { return fd_ >= 0; }
  int fd() const { return fd_; }

  enum class Status { Events, Timeout, Closed, Error };
  /// Waits up to `timeout`, reads and decodes whole events into `out` (n set). Partial events
  /// are kept across calls.
  Status read(std::span<CounterEvent> out, size_t& n, Duration timeout, std::string& error);

 private:
  int fd_ = -1;
  std::byte pending_[kCounterEventSize * 16]{};
  size_t pending_len_ = 0;
};

}  // namespace trolley::io
