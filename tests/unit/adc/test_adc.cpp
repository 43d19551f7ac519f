// ADC: the documented scaling and request plan, the driver against a pymodbus 3.0 slave (TCP and
// RTU over a pty pair) with exceptions and timeouts, and the IIO backend on a fake sysfs tree + FIFO.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <thread>

#include "drivers/adc/adc.hpp"
#include "tests/unit/io/test_support.hpp"

using namespace trolley;
using namespace trolley::adc;
using trolley::testing::CaptureSink;
using trolley::testing::PyModbusServer;
using trolley::testing::TempDir;

namespace {
// ADAM-6017 ±5 V: 0x0000 = −5 V, 0xFFFF = +5 V (drivers/adc/README.md), written out here
// independently of ModbusChannel::volts.
double adam_volts(int raw) { return raw * 10.0 / 65535.0 - 5.0; }

std::vector<log::AdcFrame> frames_of(const CaptureSink& sink, std::vector<HostTime>* times = nullptr) {
  std::vector<log::AdcFrame> out;
  for (const auto& r : sink.of(log::RecordType::AdcFrame)) {
    log::AdcFrame f;
    if (!log::AdcFrame::decode(r.payload, f)) continue;
    out.push_back(f);
    if (times) times->push_back(r.host_time);
  }
  return out;
}
}  // namespace

TEST(AdcScaling, DefaultMapIsAdam6017PlusMinus5V) {
  const auto ch = default_channels();
  ASSERT_EQ(ch.size(), 8u);
  EXPECT_EQ(ch[0].name, "incl_cross");
  EXPECT_EQ(ch[6].name, "ref_4v8");
  EXPECT_EQ(ch[7].name, "ground");
  for (size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(ch[i].function_code, 4);
    EXPECT_EQ(ch[i].address, i);
  }
  for (int raw : {0, 1, 32767, 32768, 45875, 65535}) EXPECT_NEAR(ch[0].volts(raw), adam_volts(raw), 1e-12) << raw;
  EXPECT_DOUBLE_EQ(ch[0].volts(0), -5.0);
  EXPECT_DOUBLE_EQ(ch[0].volts(65535), 5.0);
  ModbusChannel s;
  s.is_signed = true;
  s.raw_min = -32768;
  s.raw_max = 32767;
  s.volts_min = -10;
  s.volts_max = 10;
  EXPECT_EQ(register_counts(0xFFFF, true), -1);
  EXPECT_EQ(register_counts(0xFFFF, false), 65535);
  EXPECT_NEAR(s.volts(-32768), -10.0, 1e-12);
  EXPECT_NEAR(s.volts(32767), 10.0, 1e-12);
}

TEST(AdcScaling, PlanGroupsContiguousRegisters) {
  auto reads = plan_reads(default_channels());
  ASSERT_EQ(reads.size(), 1u);
  EXPECT_EQ(reads[0].function_code, 4);
  EXPECT_EQ(reads[0].address, 0);
  EXPECT_EQ(reads[0].count, 8);
  std::vector<ModbusChannel> mixed(4);
  mixed[0].address = 10;
  mixed[1].address = 2;
  mixed[2].address = 100;
  mixed[3].function_code = 3;
  mixed[3].address = 3;
  reads = plan_reads(mixed);
  // fc3@3; fc4@2; fc4@10 (10 is 7 registers past the end of 2..2, more than max_gap 4); fc4@100.
  ASSERT_EQ(reads.size(), 4u);
  size_t covered = 0;
  for (const auto& r : reads)
    for (int c : r.channel_of) covered += c >= 0;
  EXPECT_EQ(covered, 4u);
}

TEST(AdcConfig, ValidationNamesTheKey) {
  AdcConfig c;
  c.rate_hz = 2000;
  EXPECT_EQ(validate(c), "rate_hz: must be 5..1000");
  c.rate_hz = 100;
  c.channels[3].function_code = 6;
  EXPECT_EQ(validate(c), "channels[3].function_code: must be 3 or 4");
}

TEST(AdcPymodbusTcp, FramesAtRateWithRawAndVoltsThenErrorsAndRecovery) {
  TempDir dir;
  PyModbusServer server(dir.path());
  const int regs[8] = {0, 65535, 32768, 16384, 49151, 40000, 63570, 32767};
  server.control(R"({"input": [0, 65535, 32768, 16384, 49151, 40000, 63570, 32767]})");
  const uint16_t port = server.start_tcp();
  ASSERT_NE(port, 0);
  AdcConfig cfg;
  cfg.rate_hz = 50;
  cfg.modbus.port = port;
  cfg.modbus.response_timeout = Duration::from_ms(150);
  cfg.modbus.retries = 0;
  cfg.backoff = {Duration::from_ms(20), Duration::from_ms(100), 2.0};
  CaptureSink sink;
  AdcDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run(st); });
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::AdcFrame) >= 20; }, 10));

  std::vector<HostTime> t;
  auto frames = frames_of(sink, &t);
  ASSERT_GE(frames.size(), 20u);
  for (const auto& f : frames) {
    ASSERT_EQ(f.raw.size(), 8u);
    for (size_t i = 0; i < 8; ++i) {
      EXPECT_EQ(f.raw[i], regs[i]);
      EXPECT_NEAR(f.volts[i], adam_volts(regs[i]), 1e-9);
    }
    EXPECT_GT(f.scan_duration.ns(), 0);
    EXPECT_LT(f.scan_duration.ns(), 150'000'000);
  }
  // Absolute schedule at 50 Hz: mid-scan stamps 20 ms apart on average. Tolerance: the request
  // round trip jitters by a few ms on a loaded 2-core build machine; skipped ticks (overruns)
  // would show as a larger mean.
  for (size_t i = 1; i < t.size(); ++i) EXPECT_GT(t[i], t[i - 1]);
  const double mean_ms = static_cast<double>((t.back() - t.front()).ns()) / 1e6 / static_cast<double>(t.size() - 1);
  EXPECT_NEAR(mean_ms, 20.0, drv.overruns() == 0 ? 2.0 : 10.0) << "overruns " << drv.overruns();

  // Exception responses: counted, reported as DeviceStatus Error, driver keeps polling.
  const size_t before = frames.size();
  server.control(R"({"input": [1, 2, 3, 4, 5, 6, 7, 8], "exception": true})");
  ASSERT_TRUE(CaptureSink::wait_for([&] { return drv.status().errors >= 5; }, 5));
  auto st = sink.statuses();
  ASSERT_FALSE(st.empty());
  EXPECT_TRUE(std::any_of(st.begin(), st.end(), [](const log::DeviceStatus& s) {
    return s.state == log::DeviceState::Error && s.text.find("exception") != std::string::npos;
  }));
  // Timeouts (the slave stalls longer than the response timeout).
  server.control(R"({"input": [1, 2, 3, 4, 5, 6, 7, 8], "stall_s": 0.3})");
  const uint64_t errors_before = drv.status().errors;
  ASSERT_TRUE(CaptureSink::wait_for([&] { return drv.status().errors >= errors_before + 2; }, 5));
  EXPECT_NE(drv.status().last_error.find("timeout"), std::string::npos) << drv.status().last_error;
  // Recovery: frames with the new values and a "recovered" Connected record.
  server.control(R"({"input": [1, 2, 3, 4, 5, 6, 7, 8]})");
  ASSERT_TRUE(CaptureSink::wait_for([&] {
    auto f = frames_of(sink);
    return f.size() > before + 5 && f.back().raw[7] == 8;
  }, 10));
  st = sink.statuses();
  EXPECT_EQ(st.front().state, log::DeviceState::Connected);
  EXPECT_TRUE(std::any_of(st.begin(), st.end(), [](const log::DeviceStatus& s) {
    return s.state == log::DeviceState::Connected && s.text.find("recovered") != std::string::npos;
  }));
  // Error records are rate-limited but carry the running count.
  uint32_t max_count = 0;
  for (const auto& s : st) max_count = std::max(max_count, s.error_count);
  EXPECT_GE(max_count, 5u);
  EXPECT_LT(st.size(), static_cast<size_t>(drv.status().errors) + 3);
  th.request_stop();
  th.join();
  EXPECT_EQ(drv.status().state, "stopped");
}

// Header time is mid-scan: the slave answers 60 ms late, so a scan spans >= 60 ms and its stamp
// lies half a scan before the frame is pushed (which happens right after the answer).
TEST(AdcPymodbusTcp, HostTimeIsMidScan) {
  TempDir dir;
  PyModbusServer server(dir.path());
  server.control(R"({"input": [1, 2, 3, 4, 5, 6, 7, 8], "stall_s": 0.06})");
  const uint16_t port = server.start_tcp();
  ASSERT_NE(port, 0);
  AdcConfig cfg;
  cfg.rate_hz = 5;
  cfg.modbus.port = port;
  cfg.modbus.response_timeout = Duration::from_ms(500);
  CaptureSink sink;
  AdcDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run(st); });
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::AdcFrame) >= 3; }, 10));
  th.request_stop();
  th.join();
  for (const auto& r : sink.of(log::RecordType::AdcFrame)) {
    log::AdcFrame f;
    ASSERT_TRUE(log::AdcFrame::decode(r.payload, f));
    EXPECT_GE(f.scan_duration.ns(), 60'000'000);
    EXPECT_LT(f.scan_duration.ns(), 400'000'000);
    const Duration to_push = r.pushed_at - r.host_time;
    EXPECT_GE(to_push.ns(), f.scan_duration.ns() / 2);
    // Encoding and pushing the frame after the answer: well under 20 ms even on a loaded machine.
    EXPECT_LT(to_push.ns(), f.scan_duration.ns() / 2 + 20'000'000);
  }
}

TEST(AdcPymodbusTcp, ServerDownAtStartIsRetriedWithBackoff) {
  TempDir dir;
  AdcConfig cfg;
  cfg.rate_hz = 20;
  cfg.modbus.port = trolley::testing::free_port();
  cfg.backoff = {Duration::from_ms(20), Duration::from_ms(50), 2.0};
  CaptureSink sink;
  AdcDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run(st); });
  ASSERT_TRUE(CaptureSink::wait_for([&] { return drv.status().errors >= 3; }, 5));
  EXPECT_EQ(drv.status().state, "disconnected");
  const auto st = sink.statuses();
  ASSERT_FALSE(st.empty());
  EXPECT_EQ(st.front().state, log::DeviceState::Disconnected);
  EXPECT_NE(st.front().text.find("connect"), std::string::npos) << st.front().text;
  // Open failures are counted every time but recorded at most once per second.
  EXPECT_LT(st.size(), static_cast<size_t>(drv.status().errors));
  // The slave comes up on the port the driver keeps trying.
  PyModbusServer server(dir.path());
  server.control(R"({"input": [10, 20, 30, 40, 50, 60, 70, 80]})");
  ASSERT_EQ(server.start_tcp(cfg.modbus.port), cfg.modbus.port);
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::AdcFrame) >= 3; }, 10));
  EXPECT_EQ(frames_of(sink).back().raw[7], 80);
  EXPECT_EQ(drv.status().state, "connected");
  EXPECT_EQ(sink.statuses().back().state, log::DeviceState::Connected);
  th.request_stop();
  th.join();
}

TEST(AdcPymodbusRtu, FramesOverPtyPair) {
  TempDir dir;
  PyModbusServer server(dir.path());
  server.control(R"({"input": [100, 200, 300, 400, 500, 600, 700, 800]})");
  const std::string dev = server.start_rtu(38400);
  ASSERT_FALSE(dev.empty());
  AdcConfig cfg;
  cfg.rate_hz = 10;
  cfg.modbus.transport = io::ModbusConfig::Transport::Rtu;
  cfg.modbus.device = dev;
  cfg.modbus.baud = 38400;
  cfg.modbus.response_timeout = Duration::from_ms(300);
  CaptureSink sink;
  AdcDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run(st); });
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::AdcFrame) >= 5; }, 10));
  th.request_stop();
  th.join();
  const auto f = frames_of(sink);
  EXPECT_EQ(f.back().raw[0], 100);
  EXPECT_EQ(f.back().raw[7], 800);
  EXPECT_NEAR(f.back().volts[7], adam_volts(800), 1e-9);
}

TEST(AdcIioFakeSysfsAndFifoSeam, FramesFromKernelScansWithTimestamps) {
  TempDir tmp;
  const auto sys = tmp.path() / "iio:device1";
  std::filesystem::create_directories(sys / "scan_elements");
  std::filesystem::create_directories(sys / "buffer");
  auto put = [](const std::filesystem::path& p, const std::string& s) { std::ofstream(p) << s << "\n"; };
  for (int i = 0; i < 2; ++i) {
    const std::string ch = "in_voltage" + std::to_string(i);
    put(sys / "scan_elements" / (ch + "_en"), "0");
    put(sys / "scan_elements" / (ch + "_index"), std::to_string(i));
    put(sys / "scan_elements" / (ch + "_type"), "be:s16/16>>0");
  }
  put(sys / "scan_elements" / "in_timestamp_en", "0");
  put(sys / "scan_elements" / "in_timestamp_index", "2");
  put(sys / "scan_elements" / "in_timestamp_type", "le:s64/64>>0");
  put(sys / "in_voltage_scale", "0.125");  // mV per LSB
  put(sys / "in_voltage_offset", "-8");
  put(sys / "buffer" / "enable", "0");
  put(sys / "buffer" / "length", "2");
  put(sys / "sampling_frequency", "1");
  const auto dev = tmp.path() / "iio_device1";
  ASSERT_EQ(mkfifo(dev.c_str(), 0600), 0);
  const int wfd = ::open(dev.c_str(), O_RDWR | O_NONBLOCK);
  ASSERT_GE(wfd, 0);

  AdcConfig cfg;
  cfg.backend = AdcConfig::Backend::Iio;
  cfg.rate_hz = 100;
  cfg.iio.device = dev.string();
  cfg.iio.sysfs_dir = sys.string();
  cfg.iio.channels = {"in_voltage1", "in_voltage0"};  // record order differs from scan order
  CaptureSink sink;
  AdcDriver drv(cfg, sink);
  std::jthread th([&](std::stop_token st) { drv.run(st); });
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::DeviceStatus) >= 1; }, 5));
  std::ifstream sf(sys / "sampling_frequency");
  double hz = 0;
  sf >> hz;
  EXPECT_EQ(hz, 100.0);
  // Two scans: big-endian s16 channels, pad to 8, s64 timestamp (host order).
  std::vector<std::byte> bytes;
  auto scan = [&](int16_t v0, int16_t v1, int64_t ts) {
    const uint16_t u0 = static_cast<uint16_t>(v0), u1 = static_cast<uint16_t>(v1);
    const std::byte s[8] = {std::byte(u0 >> 8), std::byte(u0 & 0xFF), std::byte(u1 >> 8), std::byte(u1 & 0xFF)};
    bytes.insert(bytes.end(), s, s + 8);
    const auto* p = reinterpret_cast<const std::byte*>(&ts);
    bytes.insert(bytes.end(), p, p + 8);
  };
  scan(1000, -1000, 7'000'000'000);
  scan(-32768, 32767, 7'010'000'000);
  ASSERT_EQ(write(wfd, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  ASSERT_TRUE(CaptureSink::wait_for([&] { return sink.count(log::RecordType::AdcFrame) >= 2; }, 5));
  // No more scans: after max(1 s, 10 periods) the silence is a counted, reported error.
  ASSERT_TRUE(CaptureSink::wait_for([&] { return drv.status().errors >= 1; }, 5));
  EXPECT_NE(drv.status().last_error.find("stall"), std::string::npos) << drv.status().last_error;
  th.request_stop();
  th.join();
  std::vector<HostTime> t;
  const auto f = frames_of(sink, &t);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].raw[0], -1000);  // in_voltage1 first, as configured
  EXPECT_EQ(f[0].raw[1], 1000);
  EXPECT_NEAR(f[0].volts[0], (-1000 - 8) * 0.125 / 1000.0, 1e-12);
  EXPECT_NEAR(f[1].volts[1], (-32768 - 8) * 0.125 / 1000.0, 1e-12);
  EXPECT_EQ(t[0].ns(), 7'000'000'000);
  EXPECT_EQ(t[1].ns(), 7'010'000'000);
  ::close(wfd);
}
