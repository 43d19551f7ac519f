#pragma once
// ProxySink: the RecordSink a driver is given for its whole life. It forwards to the RingSink of
// the current run while recording and discards (counting) while idle, so every run starts with
// fresh rings and per-source sequence numbers from 0, and an idle daemon never fills a ring.
// A tap sees every record before it is forwarded, recording or not (the daemon uses it to feed
// the receivers' TimeMessage records to the clock model).
//
// Switching targets is safe against concurrent pushes: push() announces itself in `busy_` before
// it loads the target (both seq_cst), and detach() clears the target and then waits until no
// push is in flight, so after detach() returns nobody touches the old ring's producer side.
#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>

#include "daq/log/ring_sink.hpp"

namespace trolley::daq {

class ProxySink final : public log::RecordSink {
 public:
  /// Called for every pushed record on the producer's thread; must not block.
  using Tap = std::function<void(log::RecordType, HostTime, std::span<const std::byte>)>;
  explicit ProxySink(Tap tap = {}) : tap_(std::move(tap)) {}

  bool push(log::RecordType type, HostTime host_time, std::span<const std::byte> payload,
            uint32_t flags = log::kFlagNone) override {
    if (tap_) tap_(type, host_time, payload);
    busy_.fetch_add(1, std::memory_order_seq_cst);
    log::RingSink* t = target_.load(std::memory_order_seq_cst);
    bool ok = true;
    if (t) {
      ok = t->push(type, host_time, payload, flags | extra_flags_);
    } else {
      idle_discarded_.fetch_add(1, std::memory_order_relaxed);
    }
    busy_.fetch_sub(1, std::memory_order_release);
    offered_.fetch_add(1, std::memory_order_relaxed);
    return ok;
  }

  /// Starts forwarding to `sink` (which must stay alive until detach() returned).
  void attach(log::RingSink* sink) { target_.store(sink, std::memory_order_seq_cst); }
  /// Stops forwarding; returns once no push into the old target is in flight.
  void detach() {
    target_.store(nullptr, std::memory_order_seq_cst);
    while (busy_.load(std::memory_order_seq_cst) != 0) std::this_thread::yield();
  }
  /// Flags ORed into every forwarded record (kFlagSimulated for the simulator's configuration).
  void set_extra_flags(uint32_t f) { extra_flags_ = f; }

  uint64_t offered() const { return offered_.load(std::memory_order_relaxed); }
  uint64_t idle_discarded() const { return idle_discarded_.load(std::memory_order_relaxed); }

 private:
  Tap tap_;
  uint32_t extra_flags_ = 0;
  std::atomic<log::RingSink*> target_{nullptr};
  std::atomic<int> busy_{0};
  std::atomic<uint64_t> offered_{0}, idle_discarded_{0};
};

}  // namespace trolley::daq
