#include "daq/log/ring_sink.hpp"

#include <array>
#include <thread>

#include "daq/log/bytes.hpp"

namespace trolley::log {
namespace {
void bump(std::atomic<uint64_t>& a, uint64_t d) {
  a.store(a.load(std::memory_order_relaxed) + d, std::memory_order_relaxed);
}
constexpr size_t kGapPayload = 8 + 8 + 8 + 8 + 1;  // Gap::encode layout (docs/log-format.md)
}  // namespace

RingSink::RingSink(uint16_t source, size_t ring_bytes, const GpsStamper* stamper, bool multi_producer)
    : source_(source), stamper_(stamper), multi_producer_(multi_producer), ring_(ring_bytes) {}

bool RingSink::push(RecordType type, HostTime host_time, std::span<const std::byte> payload,
                    uint32_t flags) {
  if (!multi_producer_) return push_locked(type, host_time, payload, flags);
  while (lock_.test_and_set(std::memory_order_acquire)) std::this_thread::yield();
  const bool ok = push_locked(type, host_time, payload, flags);
  lock_.clear(std::memory_order_release);
  return ok;
}

void RingSink::lose(HostTime t, size_t bytes) {
  if (pending_records_.load(std::memory_order_relaxed) == 0) first_lost_ = t;
  last_lost_ = t;
  bump(pending_records_, 1);
  pending_bytes_ += bytes;
  bump(lost_records_, 1);
  bump(lost_bytes_, bytes);
}

bool RingSink::try_emit_gap(HostTime now) {
  // Encoded on the stack: no allocation on the producer's path.
  std::array<std::byte, kGapPayload> p{};
  const uint64_t recs = pending_records_.load(std::memory_order_relaxed);
  const int64_t first = first_lost_.ns(), last = last_lost_.ns();
  const uint8_t reason = 1;
  std::memcpy(p.data() + 0, &recs, 8);
  std::memcpy(p.data() + 8, &pending_bytes_, 8);
  std::memcpy(p.data() + 16, &first, 8);
  std::memcpy(p.data() + 24, &last, 8);
  std::memcpy(p.data() + 32, &reason, 1);
  RecordHeader h;
  h.type = RecordType::Gap;
  h.source = source_;
  h.sequence = next_seq_;
  h.host_time = now;
  h.flags = 0;
  h.gps_time_ns = stamper_ ? stamper_->gps_ns(now, h.flags) : kUnknownTimeNs;
  if (!ring_.try_push(h, p)) return false;
  ++next_seq_;
  pending_records_.store(0, std::memory_order_relaxed);
  pending_bytes_ = 0;
  bump(pushed_records_, 1);
  bump(pushed_bytes_, p.size());
  bump(gaps_, 1);
  return true;
}

bool RingSink::push_locked(RecordType type, HostTime host_time, std::span<const std::byte> payload,
                           uint32_t flags) {
  if (pending_records_.load(std::memory_order_relaxed) != 0 && !try_emit_gap(host_time)) {
    ++next_seq_;  // the dropped record still consumed its sequence number
    lose(host_time, payload.size());
    return false;
  }
  RecordHeader h;
  h.type = type;
  h.source = source_;
  h.sequence = next_seq_++;
  h.host_time = host_time;
  h.flags = flags;
  h.gps_time_ns = stamper_ ? stamper_->gps_ns(host_time, h.flags) : kUnknownTimeNs;
  if (!ring_.try_push(h, payload)) {
    lose(host_time, payload.size());
    return false;
  }
  bump(pushed_records_, 1);
  bump(pushed_bytes_, payload.size());
  return true;
}

RingSinkCounters RingSink::counters() const {
  RingSinkCounters c;
  c.pushed_records = pushed_records_.load(std::memory_order_relaxed);
  c.pushed_bytes = pushed_bytes_.load(std::memory_order_relaxed);
  c.lost_records = lost_records_.load(std::memory_order_relaxed);
  c.lost_bytes = lost_bytes_.load(std::memory_order_relaxed);
  c.gaps = gaps_.load(std::memory_order_relaxed);
  c.fill_fraction = ring_.fill_fraction();
  return c;
}

}  // namespace trolley::log
