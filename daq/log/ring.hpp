#pragma once
// Lock-free single-producer / single-consumer ring of variable-size records.
//
// One producer thread calls try_push(); one consumer thread calls drain()/pop(). The byte buffer
// is allocated once in the constructor; nothing allocates afterwards. Positions are 64-bit byte
// counters that only grow (they never wrap in practice: 2^64 bytes), the slot is `pos & mask`.
//
// Slot layout (every slot starts on an 8-byte boundary):
//   u32 slot_bytes   size of the whole slot incl. this word, padded to 8; 0 = "wrap to 0"
//   u32 reserved
//   RecordHeader     (trivially copied, sizeof(RecordHeader) bytes)
//   payload          header.payload_len bytes, then padding
// When a slot does not fit contiguously before the end of the buffer, the producer writes a wrap
// word (0) there and places the slot at offset 0; the skipped bytes count as used until the
// consumer passes them.
//
// Memory ordering: the producer writes the slot, then publishes head_ with release; the consumer
// loads head_ with acquire, reads the slot, then publishes tail_ with release; the producer loads
// tail_ with acquire before reusing bytes. Each side caches the other's position to avoid
// cache-line ping-pong on every record.
//
// A full ring never blocks: try_push() returns false and counts the loss (lost_records(),
// lost_bytes()); what to do about it (a Gap record) is RingSink's policy.
#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>

#include "daq/log/records.hpp"

namespace trolley::log {

class SpscRing {
 public:
  /// Bytes of ring overhead per record besides the payload (slot word + header), before padding.
  static constexpr size_t kSlotOverhead = 8 + sizeof(RecordHeader);

  /// Ring slot size of a record with `payload_len` bytes (padded to 8).
  static constexpr size_t slot_size(size_t payload_len) {
    return (kSlotOverhead + payload_len + 7) & ~size_t{7};
  }

  /// `capacity_bytes` is rounded up to a power of two (minimum 256). The largest record that can
  /// ever be pushed has slot_size(payload) <= capacity()/2 (so a wrap never makes it unpushable).
  explicit SpscRing(size_t capacity_bytes)
      : cap_(std::bit_ceil(capacity_bytes < 256 ? size_t{256} : capacity_bytes)),
        mask_(cap_ - 1),
        buf_(new std::byte[cap_]) {}

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  size_t capacity() const { return cap_; }
  /// Largest payload try_push() can ever accept.
  size_t max_payload() const { return cap_ / 2 - kSlotOverhead; }

  /// Producer only. Copies header (payload_len is set from payload.size()) and payload into the
  /// ring; returns false when there is no room (counted in lost_records()/lost_bytes()).
  bool try_push(const RecordHeader& header, std::span<const std::byte> payload) {
    const size_t need = slot_size(payload.size());
    if (payload.size() > max_payload()) return count_loss(payload.size());
    uint64_t head = head_.load(std::memory_order_relaxed);
    const size_t off = static_cast<size_t>(head & mask_);
    const size_t contiguous = cap_ - off;
    const size_t total = need <= contiguous ? need : contiguous + need;
    if (cap_ - (head - tail_cache_) < total) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (cap_ - (head - tail_cache_) < total) return count_loss(payload.size());
    }
    if (need > contiguous) {
      const uint32_t wrap = 0;
      std::memcpy(buf_.get() + off, &wrap, sizeof wrap);
      head += contiguous;
    }
    std::byte* slot = buf_.get() + (head & mask_);
    const auto slot_bytes = static_cast<uint32_t>(need);
    std::memcpy(slot, &slot_bytes, sizeof slot_bytes);
    RecordHeader h = header;
    h.payload_len = static_cast<uint32_t>(payload.size());
    std::memcpy(slot + 8, &h, sizeof h);
    if (!payload.empty()) std::memcpy(slot + kSlotOverhead, payload.data(), payload.size());
    head_.store(head + need, std::memory_order_release);
    return true;
  }

  /// Consumer only. Calls fn(const RecordHeader&, std::span<const std::byte> payload) for up to
  /// `max_records` records in push order; the payload view is valid only during the call. Space
  /// is released to the producer after each record. Returns the number of records handed out.
  template <class F>
  size_t drain(F&& fn, size_t max_records = SIZE_MAX) {
    uint64_t tail = tail_.load(std::memory_order_relaxed);
    size_t n = 0;
    while (n < max_records) {
      if (tail == head_cache_) {
        head_cache_ = head_.load(std::memory_order_acquire);
        if (tail == head_cache_) break;
      }
      const std::byte* slot = buf_.get() + (tail & mask_);
      uint32_t slot_bytes;
      std::memcpy(&slot_bytes, slot, sizeof slot_bytes);
      if (slot_bytes == 0) {  // wrap word: skip to the start of the buffer
        tail += cap_ - (tail & mask_);
        continue;
      }
      RecordHeader h;
      std::memcpy(&h, slot + 8, sizeof h);
      fn(static_cast<const RecordHeader&>(h), std::span<const std::byte>(slot + kSlotOverhead, h.payload_len));
      tail += slot_bytes;
      tail_.store(tail, std::memory_order_release);
      ++n;
    }
    tail_.store(tail, std::memory_order_release);
    return n;
  }

  /// Consumer only: true when the consumer sees no record (may be stale by the time it returns).
  bool empty() const {
    return tail_.load(std::memory_order_relaxed) == head_.load(std::memory_order_acquire);
  }

  /// Any thread: bytes in use (including wrap padding) / capacity, in [0, 1]. Approximate.
  double fill_fraction() const {
    const uint64_t t = tail_.load(std::memory_order_acquire);
    const uint64_t h = head_.load(std::memory_order_acquire);
    return h >= t ? static_cast<double>(h - t) / static_cast<double>(cap_) : 0.0;
  }
  /// Any thread: records / payload bytes that try_push() refused.
  uint64_t lost_records() const { return lost_records_.load(std::memory_order_relaxed); }
  uint64_t lost_bytes() const { return lost_bytes_.load(std::memory_order_relaxed); }

 private:
  bool count_loss(size_t payload_bytes) {
    // Single writer: load + store is enough and cheaper than fetch_add.
    lost_records_.store(lost_records_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    lost_bytes_.store(lost_bytes_.load(std::memory_order_relaxed) + payload_bytes, std::memory_order_relaxed);
    return false;
  }

  const size_t cap_;
  const uint64_t mask_;
  std::unique_ptr<std::byte[]> buf_;
  // Producer side.
  alignas(64) std::atomic<uint64_t> head_{0};
  uint64_t tail_cache_ = 0;
  std::atomic<uint64_t> lost_records_{0};
  std::atomic<uint64_t> lost_bytes_{0};
  // Consumer side.
  alignas(64) std::atomic<uint64_t> tail_{0};
  uint64_t head_cache_ = 0;
  alignas(64) char pad_[1] = {};
};

}  // namespace trolley::log
