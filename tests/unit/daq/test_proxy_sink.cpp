// ProxySink: switching the target ring while a producer pushes loses nothing silently — every
// offered record is either discarded while idle (counted) or in exactly one run's ring.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "daq/core/proxy_sink.hpp"

using namespace trolley;
using namespace trolley::daq;

TEST(DaqProxySink, AttachDetachUnderConcurrentPushesAccountsForEveryRecord) {
  std::atomic<uint64_t> tapped{0};
  ProxySink proxy([&](log::RecordType, HostTime, std::span<const std::byte>) { ++tapped; });
  std::atomic<bool> stop{false};
  std::thread producer([&] {
    std::byte payload[48]{};
    while (!stop.load()) proxy.push(log::RecordType::RawBytes, host_now(), payload);
  });
  uint64_t in_rings = 0;
  for (int run = 0; run < 50; ++run) {
    log::RingSink ring(1, 1 << 20);
    proxy.attach(&ring);
    std::this_thread::sleep_for(std::chrono::microseconds(300));
    proxy.detach();  // after this no push touches `ring`
    uint64_t drained = 0;
    int64_t last_seq = -1;
    ring.ring().drain([&](const log::RecordHeader& h, std::span<const std::byte>) {
      if (drained == 0) {
        EXPECT_EQ(h.sequence, 0u);  // each run's ring starts at sequence 0
      }
      EXPECT_GT(static_cast<int64_t>(h.sequence), last_seq);
      last_seq = static_cast<int64_t>(h.sequence);
      ++drained;
    });
    const auto c = ring.counters();
    EXPECT_EQ(drained, c.pushed_records);
    // Gap records (if the ring filled under load) are the sink's own, not offered by the producer.
    in_rings += c.pushed_records - c.gaps + c.lost_records;
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  stop = true;
  producer.join();
  EXPECT_GT(in_rings, 0u);
  EXPECT_GT(proxy.idle_discarded(), 0u);
  EXPECT_EQ(proxy.offered(), proxy.idle_discarded() + in_rings);
  EXPECT_EQ(tapped.load(), proxy.offered());
}
