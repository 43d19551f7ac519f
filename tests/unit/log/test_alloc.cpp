// Hot paths do not allocate after start-up: RingSink::push (including loss and Gap records),
// SpscRing::drain, and RunWriter::append within a segment (batches handed to the I/O thread).
// Global operator new is replaced in this binary and counts while `g_counting` is set.
// GCC flags free() in the replaced operator delete as "mismatched" with inlined library code that
// calls operator new; the pair below is consistent (malloc / free).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "daq/log/ring_sink.hpp"
#include "daq/log/writer.hpp"
#include "tests/unit/log/log_test_util.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<uint64_t> g_allocs{0};
}  // namespace

void* operator new(size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }

using namespace trolley;
using namespace trolley::log;
using namespace trolley::log::testing;

TEST(LogAllocation, RingSinkPushAndDrainDoNotAllocate) {
  RingSink sink(1, 8 << 10);
  std::vector<std::byte> p(300, std::byte{1});
  uint64_t seen = 0;
  auto fn = [&](const RecordHeader&, std::span<const std::byte>) { ++seen; };
  g_allocs = 0;
  g_counting = true;
  for (int i = 0; i < 10000; ++i) {
    (void)sink.push(RecordType::RawBytes, HostTime::from_ns(i), p);  // overflows: loss + gaps
    if (i % 50 == 0) sink.ring().drain(fn);
  }
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0u);
  EXPECT_GT(sink.counters().gaps, 0u);
  EXPECT_GT(seen, 0u);
}

TEST(LogAllocation, WriterAppendDoesNotAllocateWithinASegment) {
  TempDir tmp("log-alloc");
  std::string err;
  WriterOptions opt;
  opt.buffer_bytes = 64 << 10;  // many batch hand-overs
  auto w = RunWriter::create(tmp.path() / "run", Manifest{}, opt, err);
  ASSERT_TRUE(w) << err;
  std::vector<std::byte> p(500, std::byte{7});
  RecordHeader h;
  h.type = RecordType::RawBytes;
  g_allocs = 0;
  g_counting = true;
  for (uint64_t i = 0; i < 20000; ++i) {
    h.sequence = i;
    h.host_time = HostTime::from_ns(static_cast<int64_t>(i));
    ASSERT_TRUE(w->append(h, p));
    if (i % 1000 == 0) w->poll();
  }
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0u);
  ASSERT_TRUE(w->close()) << w->error();
  EXPECT_EQ(w->counters().records, 20000u);
}
