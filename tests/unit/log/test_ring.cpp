#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <thread>
#include <vector>

#include "daq/log/ring.hpp"
#include "daq/log/ring_sink.hpp"

using namespace trolley;
using namespace trolley::log;

namespace {
RecordHeader hdr(uint64_t seq) {
  RecordHeader h;
  h.type = RecordType::RawBytes;
  h.source = 7;
  h.sequence = seq;
  h.host_time = HostTime::from_ns(static_cast<int64_t>(seq) * 1000);
  return h;
}
/// Payload bytes are a function of (sequence, index), so the consumer can check every byte
/// without the producer's state.
std::byte pattern(uint64_t seq, size_t i) { return std::byte(static_cast<uint8_t>(seq * 31 + i * 7 + 1)); }
}  // namespace

TEST(SpscRing, SingleThreadFifoWrapAndFull) {
  SpscRing ring(1024);
  EXPECT_EQ(ring.capacity(), 1024u);
  std::vector<std::byte> p(100);
  uint64_t pushed = 0, seen = 0;
  // Fill, then alternate drain/push many times so the write position wraps repeatedly.
  for (int round = 0; round < 200; ++round) {
    while (true) {
      for (size_t i = 0; i < p.size(); ++i) p[i] = pattern(pushed, i);
      if (!ring.try_push(hdr(pushed), std::span(p).first(pushed % 101))) break;
      ++pushed;
    }
    ring.drain(
        [&](const RecordHeader& h, std::span<const std::byte> pl) {
          ASSERT_EQ(h.sequence, seen);
          ASSERT_EQ(pl.size(), seen % 101);
          for (size_t i = 0; i < pl.size(); ++i) ASSERT_EQ(pl[i], pattern(seen, i));
          ++seen;
        },
        3);
  }
  ring.drain([&](const RecordHeader& h, std::span<const std::byte>) { EXPECT_EQ(h.sequence, seen++); });
  EXPECT_EQ(seen, pushed);
  EXPECT_EQ(ring.lost_records(), 200u);  // exactly one refused push per round
  EXPECT_TRUE(ring.empty());
  // Too large for the ring ever: refused and counted, not stuck.
  std::vector<std::byte> big(ring.max_payload() + 1);
  EXPECT_FALSE(ring.try_push(hdr(0), big));
  EXPECT_EQ(ring.lost_bytes() >= big.size(), true);
  std::vector<std::byte> max(ring.max_payload());
  EXPECT_TRUE(ring.try_push(hdr(0), max));
}

namespace {
struct StressResult {
  uint64_t received = 0, payload_bytes = 0, order_errors = 0, content_errors = 0;
  uint64_t missed = 0;  ///< sum of sequence jumps seen by the consumer
};
/// One producer pushes `n` records of random size 0..max_len into a ring of `ring_bytes`, one
/// consumer checks order and content. With `yield_consumer`, the consumer is slowed down.
StressResult stress(size_t ring_bytes, uint64_t n, size_t max_len, bool slow_consumer, uint64_t& lost) {
  SpscRing ring(ring_bytes);
  std::atomic<bool> done{false};
  StressResult r;
  std::thread consumer([&] {
    uint64_t expect = 0;
    auto fn = [&](const RecordHeader& h, std::span<const std::byte> pl) {
      if (h.sequence < expect) ++r.order_errors;
      r.missed += h.sequence - expect;
      expect = h.sequence + 1;
      if (pl.size() != h.payload_len) ++r.content_errors;
      for (size_t i = 0; i < pl.size(); ++i)
        if (pl[i] != pattern(h.sequence, i)) {
          ++r.content_errors;
          break;
        }
      ++r.received;
      r.payload_bytes += pl.size();
    };
    while (!done.load(std::memory_order_acquire)) {
      if (ring.drain(fn, slow_consumer ? 8 : 4096) == 0 || slow_consumer) std::this_thread::yield();
    }
    ring.drain(fn);
    r.missed += n - expect;  // records lost after the last one seen
  });
  std::mt19937_64 rng(12345);
  std::vector<std::byte> p(max_len);
  for (size_t i = 0; i < max_len; ++i) p[i] = std::byte{0};
  for (uint64_t s = 0; s < n; ++s) {
    const size_t len = static_cast<size_t>(rng() % (max_len + 1));
    for (size_t i = 0; i < len; ++i) p[i] = pattern(s, i);
    if (slow_consumer) {
      (void)ring.try_push(hdr(s), std::span(p).first(len));
    } else {
      while (!ring.try_push(hdr(s), std::span(p).first(len))) std::this_thread::yield();
    }
  }
  done.store(true, std::memory_order_release);
  consumer.join();
  lost = ring.lost_records();
  return r;
}
}  // namespace

TEST(SpscRing, StressTwoThreadsRandomSizesNothingLostWhenConsumerKeepsUp) {
  // The producer retries when full (so capacity "suffices" by construction): every record must
  // arrive once, in order, byte-exact. 2 million records of 0..64 bytes through a 64 KiB ring.
  uint64_t lost = 0;
  const uint64_t n = 2'000'000;
  const auto r = stress(64 << 10, n, 64, false, lost);  // random sizes 0..64 B
  EXPECT_EQ(r.received, n);
  EXPECT_EQ(r.order_errors, 0u);
  EXPECT_EQ(r.content_errors, 0u);
  EXPECT_EQ(r.missed, 0u);
  // Each failed attempt (retried) was counted as a loss by the ring; the retry then succeeded,
  // so here lost counts attempts, not data: nothing to assert beyond order and content.
  (void)lost;
}

TEST(SpscRing, StressUndersizedRingCountedLossEqualsWhatConsumerMissed) {
  uint64_t lost = 0;
  const uint64_t n = 1'000'000;
  const auto r = stress(4096, n, 200, true, lost);
  EXPECT_EQ(r.order_errors, 0u);
  EXPECT_EQ(r.content_errors, 0u);
  EXPECT_GT(lost, 0u) << "the test must actually overflow the ring";
  EXPECT_EQ(r.received + lost, n);
  EXPECT_EQ(r.missed, lost);
}

namespace {
class FixedStamper : public GpsStamper {
 public:
  int64_t gps_ns(HostTime t, uint32_t& flags) const override {
    flags |= kFlagGpsTimeCoarse;
    return t.ns() + 1'000'000'000'000;
  }
};
}  // namespace

TEST(RingSink, StampsSequenceAndGpsAndEmitsGapAfterLoss) {
  FixedStamper stamper;
  RingSink sink(5, 512, &stamper);
  std::vector<std::byte> p(100, std::byte{0xAB});
  int accepted = 0, refused = 0;
  for (int i = 0; i < 10; ++i) (sink.push(RecordType::RawBytes, HostTime::from_ns(i), p) ? accepted : refused)++;
  ASSERT_GT(refused, 0);
  EXPECT_TRUE(sink.gap_pending());
  std::vector<RecordHeader> got;
  std::vector<std::vector<std::byte>> payloads;
  auto collect = [&](const RecordHeader& h, std::span<const std::byte> pl) {
    got.push_back(h);
    payloads.emplace_back(pl.begin(), pl.end());
  };
  sink.ring().drain(collect);
  ASSERT_EQ(got.size(), static_cast<size_t>(accepted));
  EXPECT_TRUE(sink.push(RecordType::Marker, HostTime::from_ns(100), std::span(p).first(4)));
  sink.ring().drain(collect);
  ASSERT_EQ(got.size(), static_cast<size_t>(accepted) + 2);
  const RecordHeader& gap = got[got.size() - 2];
  EXPECT_EQ(gap.type, RecordType::Gap);
  EXPECT_EQ(gap.source, 5);
  Gap g;
  ASSERT_TRUE(Gap::decode(payloads[payloads.size() - 2], g));
  EXPECT_EQ(g.lost_records, static_cast<uint64_t>(refused));
  EXPECT_EQ(g.lost_bytes, static_cast<uint64_t>(refused) * 100);
  EXPECT_EQ(g.first_lost, HostTime::from_ns(accepted));
  EXPECT_EQ(g.last_lost, HostTime::from_ns(9));
  EXPECT_EQ(g.reason, 1);
  // Sequence numbers count the lost records too: the jump before the gap equals the loss.
  EXPECT_EQ(gap.sequence, static_cast<uint64_t>(10));
  EXPECT_EQ(got.back().sequence, 11u);
  EXPECT_EQ(got.back().type, RecordType::Marker);
  EXPECT_EQ(got.back().gps_time_ns, 100 + 1'000'000'000'000);
  EXPECT_EQ(got.back().flags & kFlagGpsTimeCoarse, kFlagGpsTimeCoarse);
  const auto c = sink.counters();
  EXPECT_EQ(c.lost_records, static_cast<uint64_t>(refused));
  EXPECT_EQ(c.gaps, 1u);
  EXPECT_EQ(c.pushed_records, static_cast<uint64_t>(accepted) + 2);
  EXPECT_FALSE(sink.gap_pending());
}

TEST(RingSink, StressLossIsReportedExactlyByGapRecordsAndSequenceJumps) {
  // A fast producer and a deliberately slow consumer through a 8 KiB ring: many losses. The
  // consumer knows nothing but what it reads: every sequence jump must be explained by the Gap
  // record that follows it, and received + reported lost must be everything produced.
  RingSink sink(3, 8 << 10);
  const uint64_t n = 500'000;
  std::atomic<bool> done{false};
  uint64_t data_seen = 0, gap_lost = 0, gap_bytes = 0, unexplained = 0, content_errors = 0, gaps = 0;
  std::thread consumer([&] {
    uint64_t expect = 0, jump = 0;
    auto fn = [&](const RecordHeader& h, std::span<const std::byte> pl) {
      jump += h.sequence - expect;
      expect = h.sequence + 1;
      if (h.type == RecordType::Gap) {
        Gap g;
        if (!Gap::decode(pl, g)) ++content_errors;
        if (g.lost_records != jump) ++unexplained;
        gap_lost += g.lost_records;
        gap_bytes += g.lost_bytes;
        jump = 0;
        ++gaps;
        return;
      }
      if (jump != 0) ++unexplained;  // a jump not followed by a gap record
      ++data_seen;
      for (size_t i = 0; i < pl.size(); ++i)
        if (pl[i] != pattern(h.host_time.ns(), i)) {
          ++content_errors;
          break;
        }
    };
    while (!done.load(std::memory_order_acquire)) {
      sink.ring().drain(fn, 4);
      std::this_thread::yield();
    }
    sink.ring().drain(fn);
  });
  std::mt19937_64 rng(99);
  std::vector<std::byte> p(300);
  uint64_t produced_bytes = 0;
  for (uint64_t s = 0; s < n; ++s) {
    const size_t len = static_cast<size_t>(rng() % 301);
    for (size_t i = 0; i < len; ++i) p[i] = pattern(s, i);
    (void)sink.push(RecordType::RawBytes, HostTime::from_ns(static_cast<int64_t>(s)), std::span(p).first(len));
    produced_bytes += len;
  }
  // Final record (retried until accepted) forces out the pending Gap record.
  // Each refused attempt is itself a lost record (a retry is a new record to the sink).
  uint64_t attempts = 1;
  while (!sink.push(RecordType::Marker, HostTime::from_ns(static_cast<int64_t>(n)), {})) {
    ++attempts;
    std::this_thread::yield();
  }
  done.store(true, std::memory_order_release);
  consumer.join();
  const auto c = sink.counters();
  EXPECT_GT(c.lost_records, 0u) << "the ring must overflow for this test to mean anything";
  EXPECT_GT(gaps, 0u);
  EXPECT_EQ(unexplained, 0u);
  EXPECT_EQ(content_errors, 0u);
  EXPECT_EQ(data_seen + gap_lost, n + attempts);
  EXPECT_EQ(gap_lost, c.lost_records);
  EXPECT_EQ(gap_bytes, c.lost_bytes);
  EXPECT_EQ(c.gaps, gaps);
  (void)produced_bytes;
}
