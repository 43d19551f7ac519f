// The odometer driver's steady-state sampling does not allocate: operator new is counted on the
// driver thread between sample 10 and sample 40, for the Modbus backend (pymodbus slave on
// loopback TCP) and the GPIO backend (fd seam: pipes with struct gpioevent_data).
#include "tests/unit/io/alloc_counter.hpp"

#include <gtest/gtest.h>
#include <linux/counter.h>
#include <linux/gpio.h>
#include <unistd.h>

#include <cstring>
#include <thread>

#include "drivers/odometer/odometer.hpp"
#include "tests/unit/io/test_support.hpp"

using namespace trolley;
namespace alloc = trolley::testing::alloc;

namespace {
class CountingSink final : public log::RecordSink {
 public:
  bool push(log::RecordType type, HostTime, std::span<const std::byte>, uint32_t) override {
    if (type != log::RecordType::OdometerSample) return true;
    const uint64_t n = ++samples;
    if (n == 10) alloc::g_on = true;
    if (n == 40) alloc::g_on = false;
    return true;
  }
  std::atomic<uint64_t> samples{0};
};
}  // namespace

TEST(OdometerAlloc, SteadyStateModbusPollDoesNotAllocate) {
  alloc::g_count = 0;
  trolley::testing::TempDir dir;
  trolley::testing::PyModbusServer server(dir.path());
  server.control(R"({"counters": [{"start": 1, "step": 3}, {"start": 0, "step": 0}, {"start": 5, "step": 2}, {"start": 0, "step": 1}]})");
  const uint16_t port = server.start_tcp();
  ASSERT_NE(port, 0);
  odometer::OdometerConfig cfg;
  cfg.rate_hz = 200;
  cfg.modbus.port = port;
  CountingSink sink;
  odometer::OdometerDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) {
    alloc::count_this_thread();
    drv.run(st);
  });
  ASSERT_TRUE(trolley::testing::CaptureSink::wait_for([&] { return sink.samples.load() > 41; }, 15));
  th.request_stop();
  th.join();
  EXPECT_EQ(drv.status().errors, 0u);
  EXPECT_EQ(alloc::g_count.load(), 0u);
}

TEST(OdometerAlloc, SteadyStateGpioQuadratureDoesNotAllocate) {
  alloc::g_count = 0;
  std::array<int, 4> rd{}, wr{};
  for (size_t i = 0; i < 4; ++i) {
    int p[2];
    ASSERT_EQ(pipe(p), 0);
    rd[i] = p[0];
    wr[i] = p[1];
  }
  odometer::OdometerConfig cfg;
  cfg.backend = odometer::OdometerConfig::Backend::Gpio;
  cfg.rate_hz = 200;
  CountingSink sink;
  odometer::OdometerDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) {
    alloc::count_this_thread();
    drv.run_gpio_fds(st, rd, {false, false, false, false});
  });
  // Feed forward edges on the left encoder while samples are taken.
  uint64_t ts = 1;
  bool a = false, b = false;
  for (int i = 0; sink.samples.load() <= 41 && i < 20000; ++i) {
    const int line = i % 2;  // A, B, A, B: forward
    bool& level = line == 0 ? a : b;
    level = !level;
    gpioevent_data e{};
    e.timestamp = ts++;
    e.id = level ? GPIOEVENT_EVENT_RISING_EDGE : GPIOEVENT_EVENT_FALLING_EDGE;
    ASSERT_EQ(write(wr[static_cast<size_t>(line)], &e, sizeof e), static_cast<ssize_t>(sizeof e));
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  ASSERT_GT(sink.samples.load(), 41u);
  th.request_stop();
  th.join();
  EXPECT_EQ(drv.status().errors, 0u);
  EXPECT_EQ(alloc::g_count.load(), 0u);
  for (int fd : wr) close(fd);
}

TEST(OdometerAlloc, SteadyStateCounterChardevDoesNotAllocate) {
  alloc::g_count = 0;
  int p[2];
  ASSERT_EQ(pipe(p), 0);
  odometer::OdometerConfig cfg;
  cfg.backend = odometer::OdometerConfig::Backend::Counter;
  cfg.rate_hz = 200;
  CountingSink sink;
  odometer::OdometerDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) {
    alloc::count_this_thread();
    drv.run_counter_fd(st, p[0]);
  });
  uint64_t value = 0;
  for (int i = 0; sink.samples.load() <= 41 && i < 20000; ++i) {
    counter_event e;
    std::memset(&e, 0, sizeof e);
    e.timestamp = static_cast<uint64_t>(host_now().ns());
    e.value = value += 3;
    e.watch.component.type = COUNTER_COMPONENT_COUNT;
    e.watch.component.scope = COUNTER_SCOPE_COUNT;
    e.watch.component.parent = static_cast<uint8_t>(i % 2);
    ASSERT_EQ(write(p[1], &e, sizeof e), static_cast<ssize_t>(sizeof e));
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  ASSERT_GT(sink.samples.load(), 41u);
  th.request_stop();
  th.join();
  EXPECT_EQ(drv.status().errors, 0u);
  EXPECT_EQ(alloc::g_count.load(), 0u);
  close(p[1]);
}
