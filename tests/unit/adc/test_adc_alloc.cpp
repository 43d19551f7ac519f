// The ADC driver's steady-state poll (sleep → Modbus request → frame → push) does not allocate:
// operator new is counted on the driver thread between frame 10 and frame 40, against a
// pymodbus slave on loopback TCP.
#include "tests/unit/io/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "drivers/adc/adc.hpp"
#include "tests/unit/io/test_support.hpp"

using namespace trolley;
namespace alloc = trolley::testing::alloc;

namespace {
class CountingSink final : public log::RecordSink {
 public:
  bool push(log::RecordType type, HostTime, std::span<const std::byte>, uint32_t) override {
    if (type != log::RecordType::AdcFrame) return true;
    const uint64_t n = ++frames;
    if (n == 10) alloc::g_on = true;
    if (n == 40) alloc::g_on = false;
    return true;
  }
  std::atomic<uint64_t> frames{0};
};
}  // namespace

TEST(AdcAlloc, SteadyStateModbusPollDoesNotAllocate) {
  trolley::testing::TempDir dir;
  trolley::testing::PyModbusServer server(dir.path());
  server.control(R"({"input": [1, 2, 3, 4, 5, 6, 7, 8]})");
  const uint16_t port = server.start_tcp();
  ASSERT_NE(port, 0);
  adc::AdcConfig cfg;
  cfg.rate_hz = 200;
  cfg.modbus.port = port;
  CountingSink sink;
  adc::AdcDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) {
    alloc::count_this_thread();
    drv.run(st);
  });
  ASSERT_TRUE(trolley::testing::CaptureSink::wait_for([&] { return sink.frames.load() > 41; }, 15));
  th.request_stop();
  th.join();
  EXPECT_EQ(drv.status().errors, 0u);
  EXPECT_EQ(alloc::g_count.load(), 0u);
}
