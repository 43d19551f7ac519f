// Odometer: unwrapping and splitting, word order, the driver against a pymodbus 3.0 slave whose
// 32-bit counters cross 2^32 (TCP; RTU over a pty pair), and the counter-chardev and GPIO
// backends through their fd seams (pipes carrying struct counter_event / struct gpioevent_data).
#include <gtest/gtest.h>
#include <linux/counter.h>
#include <linux/gpio.h>
#include <unistd.h>

#include <thread>

#include "drivers/odometer/odometer.hpp"
#include "tests/unit/io/test_support.hpp"

using namespace trolley;
using namespace trolley::odometer;
using trolley::testing::CaptureSink;
using trolley::testing::PyModbusServer;
using trolley::testing::TempDir;

namespace {
std::vector<log::OdometerSample> samples_of(const CaptureSink& sink) {
  std::vector<log::OdometerSample> out;
  for (const auto& r : sink.of(log::RecordType::OdometerSample)) {
    log::OdometerSample s;
    if (log::OdometerSample::decode(r.payload, s)) out.push_back(s);
  }
  return out;
}
}  // namespace

TEST(OdometerCounting, UpCounterUnwrapsAcross2To32AndDetectsReset) {
  UpCounterUnwrap u;
  EXPECT_TRUE(u.update(4294967290u));  // base
  EXPECT_EQ(u.total(), 0u);
  EXPECT_TRUE(u.update(4294967295u));
  EXPECT_EQ(u.total(), 5u);
  EXPECT_TRUE(u.update(10u));          // wrapped: 1 (to 0) + 10
  EXPECT_EQ(u.total(), 16u);
  EXPECT_TRUE(u.update(1000u));
  EXPECT_EQ(u.total(), 1006u);
  EXPECT_FALSE(u.update(3u));          // module power-cycled: 3 − 1000 mod 2^32 ≥ 2^31
  EXPECT_EQ(u.total(), 1006u);
  EXPECT_TRUE(u.update(8u));           // re-based on 3
  EXPECT_EQ(u.total(), 1011u);
  EXPECT_TRUE(u.update(8u + 2147483647u));  // largest plausible step, 2^31 − 1
  EXPECT_EQ(u.total(), 1011u + 2147483647u);
}

TEST(OdometerCounting, SignedPositionSplitsIntoForwardAndBackward) {
  PositionSplitter s(32);
  s.update(100);
  s.update(180);                       // +80
  s.update(150);                       // −30
  s.update(4294967295u);               // −151 (through zero: 150 → −1)
  s.update(20);                        // +21
  EXPECT_EQ(s.counts().forward, 101u);
  EXPECT_EQ(s.counts().backward, 181u);
  EXPECT_EQ(s.counts().net(), -80);
  PositionSplitter s16(16);
  s16.update(65530);
  s16.update(4);                       // +10 across the 16-bit wrap
  EXPECT_EQ(s16.counts().forward, 10u);
}

TEST(OdometerCounting, WordOrders) {
  EXPECT_EQ(combine_words(0x5678, 0x1234, WordOrder::LowFirst), 0x12345678u);
  EXPECT_EQ(combine_words(0x1234, 0x5678, WordOrder::HighFirst), 0x12345678u);
}

namespace {
// Per FC 3 read n the slave returns (start + n·step) mod 2^32 (modbus_server.py "counters").
constexpr uint64_t kStart[4] = {4294967000ull, 10ull, 4294960000ull, 4294967295ull};
constexpr uint64_t kStep[4] = {123, 0, 1000, 7};

void expect_counts_follow_reads(const std::vector<log::OdometerSample>& s, bool right_inverted) {
  ASSERT_GE(s.size(), 10u);
  // Every sample is one read; counts relative to the first: sample i = i·step, straight through
  // the 2^32 wrap (counter 0 wraps at read 3, counter 2 at read 8, counter 3 at read 1).
  for (size_t i = 0; i < s.size(); ++i) {
    ASSERT_EQ(s[i].wheels.size(), 2u);
    EXPECT_EQ(s[i].wheels[0].forward, i * kStep[0]) << i;
    EXPECT_EQ(s[i].wheels[0].backward, i * kStep[1]) << i;
    const uint64_t rf = i * kStep[2], rb = i * kStep[3];
    EXPECT_EQ(s[i].wheels[1].forward, right_inverted ? rb : rf) << i;
    EXPECT_EQ(s[i].wheels[1].backward, right_inverted ? rf : rb) << i;
  }
}
std::string counters_json(const char* order) {
  std::string j = R"({"word_order": ")" + std::string(order) + R"(", "counters": [)";
  for (int k = 0; k < 4; ++k)
    j += (k ? ", " : "") + std::string(R"({"start": )") + std::to_string(kStart[k]) + R"(, "step": )" + std::to_string(kStep[k]) + "}";
  return j + "]}";
}
}  // namespace

TEST(OdometerPymodbusTcp, Adam6051LowWordFirstUnwrapsAcrossWrap) {
  TempDir dir;
  PyModbusServer server(dir.path());
  server.control(counters_json("low"));
  const uint16_t port = server.start_tcp();
  ASSERT_NE(port, 0);
  OdometerConfig cfg;
  cfg.rate_hz = 50;
  cfg.modbus.port = port;
  cfg.modbus.response_timeout = Duration::from_ms(300);
  CaptureSink sink;
  OdometerDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run(st); });
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::OdometerSample) >= 12; }, 10));
  th.request_stop();
  th.join();
  expect_counts_follow_reads(samples_of(sink), false);
  EXPECT_EQ(drv.status().errors, 0u);
}

TEST(OdometerPymodbusTcp, MoxaHighWordFirstAndInvertedRightWheel) {
  TempDir dir;
  PyModbusServer server(dir.path());
  server.control(counters_json("high"));
  const uint16_t port = server.start_tcp();
  ASSERT_NE(port, 0);
  OdometerConfig cfg;
  cfg.rate_hz = 50;
  cfg.modbus.port = port;
  cfg.word_order = WordOrder::HighFirst;
  cfg.invert = {false, true};
  CaptureSink sink;
  OdometerDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run(st); });
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::OdometerSample) >= 12; }, 10));
  th.request_stop();
  th.join();
  expect_counts_follow_reads(samples_of(sink), true);
}

TEST(OdometerPymodbusTcp, ExceptionsAndTimeoutsAreCountedAndRecovered) {
  TempDir dir;
  PyModbusServer server(dir.path());
  server.control(R"({"holding": [1, 0, 2, 0, 3, 0, 4, 0]})");
  const uint16_t port = server.start_tcp();
  ASSERT_NE(port, 0);
  OdometerConfig cfg;
  cfg.rate_hz = 20;
  cfg.modbus.port = port;
  cfg.modbus.response_timeout = Duration::from_ms(100);
  cfg.modbus.retries = 0;
  CaptureSink sink;
  OdometerDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run(st); });
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::OdometerSample) >= 2; }, 10));
  server.control(R"({"holding": [1, 0, 2, 0, 3, 0, 4, 0], "exception": true})");
  ASSERT_TRUE(CaptureSink::wait_for([&] { return drv.status().errors >= 3; }, 5));
  server.control(R"({"holding": [1, 0, 2, 0, 3, 0, 4, 0], "stall_s": 0.25})");
  const uint64_t e0 = drv.status().errors;
  ASSERT_TRUE(CaptureSink::wait_for([&] { return drv.status().errors >= e0 + 2; }, 5));
  server.control(R"({"holding": [101, 0, 2, 0, 3, 0, 4, 0]})");  // left forward advanced by 100
  ASSERT_TRUE(CaptureSink::wait_for([&] {
    auto s = samples_of(sink);
    return !s.empty() && s.back().wheels[0].forward == 100;
  }, 10));
  th.request_stop();
  th.join();
  const auto st = sink.statuses();
  bool saw_exception = false, saw_timeout = false, saw_recovered = false;
  for (const auto& s : st) {
    saw_exception |= s.state == log::DeviceState::Error && s.text.find("exception") != std::string::npos;
    saw_timeout |= s.state == log::DeviceState::Error && s.text.find("timeout") != std::string::npos;
    saw_recovered |= s.state == log::DeviceState::Connected && s.text.find("recovered") != std::string::npos;
  }
  EXPECT_TRUE(saw_exception);
  EXPECT_TRUE(saw_timeout);
  EXPECT_TRUE(saw_recovered);
  const auto s = samples_of(sink);
  EXPECT_EQ(s.back().wheels[1].forward, 0u);
}

TEST(OdometerPymodbusRtu, CountsOverPtyPair) {
  TempDir dir;
  PyModbusServer server(dir.path());
  server.control(counters_json("low"));
  const std::string dev = server.start_rtu(19200);
  ASSERT_FALSE(dev.empty());
  OdometerConfig cfg;
  cfg.rate_hz = 10;
  cfg.modbus.transport = io::ModbusConfig::Transport::Rtu;
  cfg.modbus.device = dev;
  cfg.modbus.baud = 19200;
  cfg.modbus.response_timeout = Duration::from_ms(300);
  cfg.modbus.retries = 0;  // a lost first request shows as a counted error, and skews nothing
  CaptureSink sink;
  OdometerDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run(st); });
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::OdometerSample) >= 5; }, 10));
  th.request_stop();
  th.join();
  const auto s = samples_of(sink);
  // Reads the slave answered but whose answer was lost would break i·step; with none lost:
  const uint64_t n = s.size() - 1;
  EXPECT_EQ(s.back().wheels[0].forward % kStep[0], 0u);
  EXPECT_GE(s.back().wheels[0].forward, n * kStep[0]);
  EXPECT_EQ(s.back().wheels[1].forward / kStep[2], s.back().wheels[0].forward / kStep[0]);
}

TEST(OdometerCounterFdSeam, QuadraturePositionEventsBecomeForwardBackward) {
  int p[2];
  ASSERT_EQ(pipe(p), 0);
  OdometerConfig cfg;
  cfg.backend = OdometerConfig::Backend::Counter;
  cfg.rate_hz = 50;
  cfg.count_id = {0, 1};
  CaptureSink sink;
  OdometerDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run_counter_fd(st, p[0]); });
  auto ev = [&](uint8_t count, uint64_t value, uint8_t status = 0) {
    counter_event e{};
    e.timestamp = static_cast<uint64_t>(host_now().ns());
    e.value = value;
    e.watch.component.type = COUNTER_COMPONENT_COUNT;
    e.watch.component.scope = COUNTER_SCOPE_COUNT;
    e.watch.component.parent = count;
    e.watch.event = COUNTER_EVENT_CHANGE_OF_STATE;
    e.status = status;
    ASSERT_EQ(write(p[1], &e, sizeof e), static_cast<ssize_t>(sizeof e));
  };
  ev(0, 5);             // left base
  ev(1, 0);             // right base
  ev(0, 1005);          // left +1000
  ev(1, 4294967196u);   // right −100 through zero
  ev(0, 905);           // left −100
  ev(1, 4294967246u);   // right +50
  ev(0, 0, 5);          // an event with an error status (EIO): counted, value ignored
  ASSERT_TRUE(CaptureSink::wait_for([&] {
    auto s = samples_of(sink);
    return !s.empty() && s.back().wheels[1].forward == 50 && s.back().wheels[0].backward == 100;
  }, 5));
  ASSERT_TRUE(CaptureSink::wait_for([&] { return drv.status().errors >= 1; }, 5));
  close(p[1]);  // device gone
  ASSERT_TRUE(CaptureSink::wait_for([&] { return drv.status().state == "stopped"; }, 5));
  th.join();
  const auto s = samples_of(sink).back();
  EXPECT_EQ(s.wheels[0], (log::WheelCounts{1000, 100}));
  EXPECT_EQ(s.wheels[1], (log::WheelCounts{50, 100}));
  bool saw_disconnect = false;
  for (const auto& st : sink.statuses()) saw_disconnect |= st.state == log::DeviceState::Disconnected;
  EXPECT_TRUE(saw_disconnect);
}

TEST(OdometerGpioFdSeam, QuadratureEdgesFromKernelEventLayout) {
  std::array<int, 4> rd{}, wr{};
  for (int i = 0; i < 4; ++i) {
    int p[2];
    ASSERT_EQ(pipe(p), 0);
    rd[static_cast<size_t>(i)] = p[0];
    wr[static_cast<size_t>(i)] = p[1];
  }
  OdometerConfig cfg;
  cfg.backend = OdometerConfig::Backend::Gpio;
  cfg.rate_hz = 50;
  CaptureSink sink;
  OdometerDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run_gpio_fds(st, rd, {false, false, false, false}); });
  uint64_t ts = static_cast<uint64_t>(host_now().ns());
  auto edge = [&](int line, bool rising) {
    gpioevent_data e{};
    e.timestamp = ts += 1000;
    e.id = rising ? GPIOEVENT_EVENT_RISING_EDGE : GPIOEVENT_EVENT_FALLING_EDGE;
    ASSERT_EQ(write(wr[static_cast<size_t>(line)], &e, sizeof e), static_cast<ssize_t>(sizeof e));
  };
  // Left wheel (lines 0 = A, 1 = B): two forward cycles = 8 counts.
  for (int c = 0; c < 2; ++c) {
    edge(0, true);
    edge(1, true);
    edge(0, false);
    edge(1, false);
  }
  // Right wheel (lines 2, 3): one backward cycle = 4 counts, then a duplicate edge (missed).
  edge(3, true);
  edge(2, true);
  edge(3, false);
  edge(2, false);
  edge(2, false);
  ASSERT_TRUE(CaptureSink::wait_for([&] {
    auto s = samples_of(sink);
    return !s.empty() && s.back().wheels[0].forward == 8 && s.back().wheels[1].backward == 4;
  }, 5));
  ASSERT_TRUE(CaptureSink::wait_for([&] { return drv.status().errors >= 1; }, 5));
  th.request_stop();
  th.join();
  const auto s = samples_of(sink).back();
  EXPECT_EQ(s.wheels[0], (log::WheelCounts{8, 0}));
  EXPECT_EQ(s.wheels[1], (log::WheelCounts{0, 4}));
  EXPECT_NE(drv.status().last_error.find("missed"), std::string::npos);
  for (int fd : wr) close(fd);
}
