// The GPS serial port on a pseudo-terminal, read by pyserial (Debian python3-serial). The
// reader is a separate process; both sides stamp with CLOCK_MONOTONIC.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "helpers.hpp"

namespace trolley::sim::devices::test {
namespace {

using nlohmann::json;

struct Sent {
  HostTime t0;
  std::string bytes;
};

DevicesOptions options(const TempDir& dir, uint32_t baud) {
  DevicesOptions o;
  o.gps_link = dir / "gps";
  o.gps_baud = baud;
  o.modbus_port = 0;  // any free port: tests run in parallel
  o.pps_socket = dir / "pps.sock";
  return o;
}

std::vector<json> of_type(const std::vector<json>& all, const char* type) {
  std::vector<json> out;
  for (const auto& j : all)
    if (j.value("type", "") == type) out.push_back(j);
  return out;
}

TEST(SimDevicesPty, PyserialReadsPacedNmeaWithValidChecksumsAtTheSentRate) {
  TempDir dir;
  const uint32_t baud = 9600;  // slow line: 80 bytes take 83 ms, pacing is measurable
  DeviceSet dev(options(dir, baud));
  std::string error;
  ASSERT_TRUE(dev.open(error)) << error;
  ASSERT_TRUE(std::filesystem::is_symlink(dir / "gps"));
  EXPECT_EQ(std::filesystem::read_symlink(dir / "gps").string(), dev.gps_slave_path());
  EXPECT_EQ(dev.gps_slave_path().rfind("/dev/pts/", 0), 0u);

  PythonClient py("serial_read.py", {dir / "gps", std::to_string(baud), "3.2"});
  json j;
  ASSERT_TRUE(py.next(j));
  ASSERT_EQ(j.value("type", ""), "open");

  const HostTime origin = host_now() + Duration::from_ms(100);
  const Duration period = Duration::from_ms(200);
  std::vector<Sent> sent;
  std::vector<Event> events;
  for (int k = 0; k < 12; ++k) {
    const std::string body = "GPTXT,01,01,02,sentence " + std::to_string(k) + " " +
                             std::string(static_cast<size_t>(k * 4 % 30), 'x');
    Sent s{origin + period * k, nmea(body)};
    events.push_back(NmeaOut{s.t0, kDeviceGps, s.bytes});
    sent.push_back(s);
  }
  PlayerThread player(events, dev);
  const auto lines = of_type(py.rest(), "line");
  EXPECT_EQ(py.wait(), 0);
  const PlayStats st = player.join();
  EXPECT_EQ(st.nmea_messages, 12u);

  ASSERT_EQ(lines.size(), sent.size());
  const double char_s = 10.0 / baud;  // 8N1: 10 bit times per character
  int spread = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    SCOPED_TRACE(i);
    const auto& l = lines[i];
    std::string expected = sent[i].bytes;
    expected.resize(expected.size() - 2);  // reader strips CR LF
    EXPECT_EQ(l["text"].get<std::string>(), expected);
    EXPECT_TRUE(l["checksum_ok"].get<bool>());
    const double line_s = static_cast<double>(sent[i].bytes.size()) * char_s;
    const double t_end = static_cast<double>(l["t_end_ns"].get<int64_t>()) * 1e-9;
    const double t_first = static_cast<double>(l["t_first_ns"].get<int64_t>()) * 1e-9;
    const double expected_end = sent[i].t0.seconds() + line_s;
    // Pacing: the line feed is written when its line time has passed, never before (an unpaced
    // pty would deliver it at t0, a whole line time early). Late by the reader's 20 ms read
    // timeout plus scheduling; 150 ms bounds it even on this shared 2-core machine under load.
    EXPECT_GE(t_end, expected_end - 1e-4);
    EXPECT_LE(t_end, expected_end + 0.150);
    // The bytes trickle in over the line time: a reader that is not descheduled sees the first
    // byte at least a line time minus its 20 ms read timeout (and 10 ms slack) before the last.
    if (t_end - t_first >= line_s - 0.030) ++spread;
  }
  // Most lines are seen spread out (a loaded machine may delay the reader past a whole line).
  EXPECT_GE(spread, 6);
  // Rate: 5 Hz as sent. Mean interval of line ends over 11 intervals (corrected for the
  // different line times); each end is within [0, +150 ms] of its due time.
  const double first = static_cast<double>(lines.front()["t_end_ns"].get<int64_t>()) * 1e-9;
  const double last = static_cast<double>(lines.back()["t_end_ns"].get<int64_t>()) * 1e-9;
  const double len_diff = static_cast<double>(sent.back().bytes.size()) -
                          static_cast<double>(sent.front().bytes.size());
  EXPECT_NEAR((last - first - len_diff * char_s) / 11.0, 0.2, 0.150 / 11.0);
}

TEST(SimDevicesPty, DisappearAndReturnSeenByPyserial) {
  TempDir dir;
  const uint32_t baud = 38400;
  DeviceSet dev(options(dir, baud));
  std::string error;
  ASSERT_TRUE(dev.open(error)) << error;

  PythonClient py("serial_read.py", {dir / "gps", std::to_string(baud), "3.3", "--reconnect"});
  json j;
  ASSERT_TRUE(py.next(j));
  ASSERT_EQ(j.value("type", ""), "open");

  const HostTime origin = host_now() + Duration::from_ms(100);
  const HostTime t_gone = origin + Duration::from_ms(1000);
  const HostTime t_back = origin + Duration::from_ms(1450);  // 100 ms before the next sentence
  std::vector<Sent> sent;
  std::vector<Event> events;
  bool gone_added = false, back_added = false;
  for (int k = 0; k < 30; ++k) {
    const HostTime t = origin + Duration::from_ms(50 + 100 * k);
    if (!gone_added && t > t_gone) {
      events.push_back(DeviceFault{t_gone, kDeviceGps, FaultKind::Disappear, 0});
      gone_added = true;
    }
    if (!back_added && t > t_back) {
      events.push_back(DeviceFault{t_back, kDeviceGps, FaultKind::Return, 0});
      back_added = true;
    }
    Sent s{t, nmea("GPZDA,1200" + std::to_string(10 + k) + ".00,12,12,2026,00,00")};
    events.push_back(NmeaOut{s.t0, kDeviceGps, s.bytes});
    sent.push_back(s);
  }
  PlayerThread player(events, dev);

  std::vector<json> all;
  bool checked_absent = false;
  while (py.next(j)) {
    if (j.value("type", "") == "gone" && !checked_absent) {
      // Right after pyserial saw the hang-up the device is gone: no symlink (back 0.45 s later).
      EXPECT_FALSE(std::filesystem::exists(std::filesystem::symlink_status(dir / "gps")));
      checked_absent = true;
    }
    all.push_back(j);
  }
  EXPECT_EQ(py.wait(), 0);
  player.join();
  EXPECT_TRUE(checked_absent);

  const auto gone = of_type(all, "gone");
  ASSERT_EQ(gone.size(), 1u);
  const int64_t gone_ns = gone[0]["t_ns"].get<int64_t>();
  // Seen within one read timeout (20 ms) plus scheduling slack on a loaded machine.
  EXPECT_GE(gone_ns, t_gone.ns());
  EXPECT_LE(gone_ns, t_gone.ns() + 200'000'000);
  int64_t reopen_ns = 0;
  for (const auto& e : of_type(all, "open"))
    if (e["t_ns"].get<int64_t>() > gone_ns) reopen_ns = e["t_ns"].get<int64_t>();
  ASSERT_NE(reopen_ns, 0) << "pyserial never reopened the port";
  EXPECT_GE(reopen_ns, t_back.ns());
  EXPECT_LE(reopen_ns, t_back.ns() + 300'000'000);  // 10 ms retry + open + load slack
  EXPECT_FALSE(dev.gps_slave_path().empty());
  EXPECT_EQ(std::filesystem::read_symlink(dir / "gps").string(), dev.gps_slave_path());

  // Every sentence before the disappearance arrives, none sent while absent, all after the
  // reader is back arrive; nothing arrives corrupted.
  std::vector<std::string> got;
  bool first_after_reopen = true;
  for (const auto& l : of_type(all, "line")) {
    const std::string text = l["text"].get<std::string>();
    if (l["t_end_ns"].get<int64_t>() > reopen_ns && first_after_reopen) {
      first_after_reopen = false;
      // pyserial flushes the input on open: if it reopened while a sentence was on the line,
      // the first line is that sentence's tail. Not the device's fault; skip it.
      if (text.empty() || text[0] != '$') continue;
    }
    EXPECT_TRUE(l["checksum_ok"].get<bool>()) << l.dump();
    got.push_back(text + "\r\n");
  }
  std::vector<std::string> expected;
  for (const auto& s : sent) {
    if (s.t0 < t_gone - Duration::from_ms(20) || s.t0 > HostTime::from_ns(reopen_ns))
      expected.push_back(s.bytes);
  }
  EXPECT_EQ(got, expected);
  EXPECT_NE(dev.summary().find("1 disappearances"), std::string::npos) << dev.summary();
}

}  // namespace
}  // namespace trolley::sim::devices::test

namespace trolley::sim::devices::test {
namespace {

// A reader like drivers/io's serial transport: stamp right after read() returns and back-date
// by bytes x character time. With the emulator's pacing the estimate of each sentence's first
// byte is never early and late only by the reader's wake-up latency. Prints the figures.
TEST(SimDevicesPty, BackDatedFirstByteTimesRecoverTheSentenceStart) {
  TempDir dir;
  const uint32_t baud = 115200;
  DeviceSet dev(options(dir, baud));
  std::string error;
  ASSERT_TRUE(dev.open(error)) << error;
  const int fd = ::open((dir / "gps").c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  const int64_t char_ns = 10'000'000'000LL / baud;

  const HostTime origin = host_now() + Duration::from_ms(50);
  std::vector<Event> events;
  std::vector<HostTime> starts;
  for (int k = 0; k < 20; ++k) {
    const HostTime t = origin + Duration::from_ms(50 * k);
    events.push_back(NmeaOut{t, kDeviceGps, nmea("GPGGA,0800" + std::to_string(10 + k) +
                                                 ".00,4657.0000,N,00726.4000,E,4,12,0.9,540.0,M,47.5,M,,")});
    starts.push_back(t);
  }
  PlayerThread player(events, dev);
  std::vector<int64_t> err_ns;
  bool at_line_start = true;
  const HostTime until = origin + Duration::from_ms(50 * 20 + 1000);
  char buf[512];
  while (host_now() < until && err_ns.size() < starts.size()) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 20) <= 0) continue;
    const ssize_t n = ::read(fd, buf, sizeof buf);
    const HostTime t_ret = host_now();
    if (n <= 0) break;
    for (ssize_t i = 0; i < n; ++i) {
      // A sentence starts here: its first byte is (n - i) characters before the read returned.
      if (buf[i] == '$' && at_line_start && err_ns.size() < starts.size()) {
        const HostTime est = t_ret - Duration::from_ns((n - i) * char_ns);
        err_ns.push_back((est - starts[err_ns.size()]).ns());
      }
      at_line_start = buf[i] == '\n';
    }
  }
  ::close(fd);
  player.join();
  ASSERT_EQ(err_ns.size(), starts.size());
  std::vector<int64_t> sorted = err_ns;
  std::sort(sorted.begin(), sorted.end());
  std::printf("back-dated first byte - true start at %u baud over %zu sentences: min %.3f ms, "
              "median %.3f ms, max %.3f ms\n",
              baud, sorted.size(), static_cast<double>(sorted.front()) * 1e-6,
              static_cast<double>(sorted[sorted.size() / 2]) * 1e-6,
              static_cast<double>(sorted.back()) * 1e-6);
  // Never early: bytes are never delivered before their line time (20 ns for the integer
  // character time). An unpaced pty would put the estimate up to a whole sentence (~7 ms)
  // early whenever the reader is prompt. How late it is, is the reader's (and on a loaded
  // machine the player's) wake-up latency, printed above: not asserted, it measures the host.
  EXPECT_GE(sorted.front(), -20);
}

}  // namespace
}  // namespace trolley::sim::devices::test
