// Serial (on pty pairs: the real tty layer, no UART) and TCP transports, back-off, reconnects.
#include <arpa/inet.h>
#include <asm/ioctls.h>
#include <asm/termbits.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <thread>

#include "drivers/io/backoff.hpp"
#include "drivers/io/reporter.hpp"
#include "drivers/io/serial.hpp"
#include "drivers/io/tcp.hpp"
#include "tests/unit/io/test_support.hpp"

using namespace trolley;
using namespace trolley::io;
using trolley::testing::Pty;
using trolley::testing::TempDir;

namespace {
std::span<const std::byte> bytes_of(const char* s) { return {reinterpret_cast<const std::byte*>(s), std::strlen(s)}; }
}

TEST(SerialConfig, BitsPerCharAndCharTime) {
  SerialConfig c;
  c.path = "/dev/null";
  c.baud = 9600;
  EXPECT_EQ(bits_per_char(c), 10u);                 // start + 8 data + 1 stop
  EXPECT_EQ(char_time(c).ns(), 1041667);            // 10 / 9600 s = 1.0416667 ms
  c.data_bits = 7;
  c.parity = Parity::Even;
  c.stop_bits = 2;
  EXPECT_EQ(bits_per_char(c), 11u);
  c.baud = 500000;
  EXPECT_EQ(char_time(c).ns(), 22000);              // 11 / 500 000 s = 22 µs
  EXPECT_EQ(frame_text(c), "7E2");
  EXPECT_EQ(validate(c), "");
  c.data_bits = 9;
  EXPECT_EQ(validate(c), "data_bits: must be 5..8");
}

TEST(Backoff, DoublesUpToCapAndResets) {
  Backoff b({Duration::from_ms(100), Duration::from_ms(1000), 2.0});
  const int64_t expect_ms[] = {100, 200, 400, 800, 1000, 1000};
  for (int64_t ms : expect_ms) EXPECT_EQ(b.next().ns(), ms * 1000000);
  b.reset();
  EXPECT_EQ(b.next().ns(), 100 * 1000000);
}

TEST(SerialPty, NonStandardBaudViaTermios2AndRawMode) {
  Pty pty;
  ASSERT_TRUE(pty.open());
  SerialConfig c;
  c.path = pty.slave_path;
  c.baud = 500000;  // not a Bxxx constant: needs BOTHER
  c.stop_bits = 2;  // (parity cannot be checked on a pty: the pty driver forces CS8 and clears PARENB)
  SerialPort port(c);
  std::string error;
  ASSERT_TRUE(port.open(error)) << error;
  EXPECT_EQ(port.actual_baud(), 500000u);
  // Read the settings back independently through the tty layer.
  termios2 t{};
  ASSERT_EQ(ioctl(port.fd(), TCGETS2, &t), 0);
  EXPECT_EQ(t.c_cflag & CBAUD, static_cast<tcflag_t>(BOTHER));
  EXPECT_EQ(t.c_ospeed, 500000u);
  EXPECT_NE(t.c_cflag & CSTOPB, 0u);
  EXPECT_EQ(t.c_cflag & CRTSCTS, 0u);
  EXPECT_EQ(t.c_lflag & ICANON, 0u);
  EXPECT_EQ(t.c_lflag & ECHO, 0u);
  // Raw: CR/LF pass unchanged in both directions.
  ASSERT_EQ(write(pty.master, "a\r\nb", 4), 4);
  std::byte buf[16];
  ReadResult r = port.read(buf, Duration::from_ms(500));
  ASSERT_EQ(r.status, ReadResult::Status::Data);
  ASSERT_EQ(r.bytes, 4u);
  EXPECT_EQ(std::memcmp(buf, "a\r\nb", 4), 0);
  ASSERT_TRUE(port.write(bytes_of("x\n"), error)) << error;
  char back[4] = {};
  ASSERT_EQ(read(pty.master, back, sizeof back), 2);
  EXPECT_EQ(std::string(back, 2), "x\n");
}

TEST(SerialPty, ArrivalBackDatedByBytesTimesCharTime) {
  for (uint32_t baud : {9600u, 115200u, 500000u}) {
    Pty pty;
    ASSERT_TRUE(pty.open());
    SerialConfig c;
    c.path = pty.slave_path;
    c.baud = baud;
    SerialPort port(c);
    std::string error;
    ASSERT_TRUE(port.open(error)) << error;
    const HostTime before = host_now();
    ASSERT_EQ(write(pty.master, "$GPGGA,1*00\r\n", 13), 13);
    std::byte buf[64];
    const ReadResult r = port.read(buf, Duration::from_ms(500));
    const HostTime after = host_now();
    ASSERT_EQ(r.status, ReadResult::Status::Data);
    // Independent arithmetic: 8N1 = 10 bits per byte.
    const int64_t expect_back_ns = static_cast<int64_t>(r.bytes) * 10 * 1000000000ll / baud;
    EXPECT_NEAR(static_cast<double>((r.read_return_time - r.first_byte_time).ns()),
                static_cast<double>(expect_back_ns), 1.0 * static_cast<double>(r.bytes))  // rounding of char_time: <= 0.5 ns per byte
        << "baud " << baud;
    EXPECT_GE(r.read_return_time, before);
    EXPECT_LE(r.read_return_time, after);
  }
}

// A pty pair emulates a USB-serial adapter behind a /dev/serial/by-id style symlink: closing the
// master is the unplug (the slave sees hang-up / EIO), a new pty behind the same link is the
// re-plug. ReconnectingStream must report both and resume.
TEST(SerialPty, DeviceDisappearsAndReturnsIsReportedAndResumed) {
  TempDir dir;
  const auto link = dir.path() / "ttyGPS";
  auto pty = std::make_unique<Pty>();
  ASSERT_TRUE(pty->open());
  std::filesystem::create_symlink(pty->slave_path, link);

  SerialConfig c;
  c.path = link.string();
  c.baud = 115200;
  SerialPort port(c);
  ReconnectingStream rs(port, {Duration::from_ms(20), Duration::from_ms(80), 2.0});
  trolley::testing::CaptureSink sink;
  DeviceReporter reporter(sink);
  std::stop_source stop;
  std::byte buf[256];
  std::vector<StreamEvent::Kind> kinds;
  std::vector<HostTime> stamps;
  std::string received;
  auto step_until = [&](StreamEvent::Kind want, int max_steps) {
    for (int i = 0; i < max_steps; ++i) {
      StreamEvent ev = rs.next(stop.get_token(), buf, Duration::from_ms(50));
      report_stream_event(ev, reporter);
      kinds.push_back(ev.kind);
      if (ev.kind == StreamEvent::Kind::Data) {
        stamps.push_back(ev.read.first_byte_time);
        received.append(reinterpret_cast<const char*>(buf), ev.read.bytes);
      }
      if (ev.kind == want) return true;
    }
    return false;
  };
  ASSERT_TRUE(step_until(StreamEvent::Kind::Connected, 5));
  ASSERT_EQ(write(pty->master, "one\n", 4), 4);
  ASSERT_TRUE(step_until(StreamEvent::Kind::Data, 20));

  // Unplug: master gone, link gone.
  pty.reset();
  std::filesystem::remove(link);
  ASSERT_TRUE(step_until(StreamEvent::Kind::Disconnected, 20));
  ASSERT_TRUE(step_until(StreamEvent::Kind::OpenFailed, 5));  // link missing: ENOENT, backing off

  // Re-plug: a different pty behind the same name.
  auto pty2 = std::make_unique<Pty>();
  ASSERT_TRUE(pty2->open());
  std::filesystem::create_symlink(pty2->slave_path, link);
  ASSERT_TRUE(step_until(StreamEvent::Kind::Connected, 50));
  ASSERT_EQ(write(pty2->master, "two\n", 4), 4);
  ASSERT_TRUE(step_until(StreamEvent::Kind::Data, 20));

  EXPECT_EQ(received, "one\ntwo\n");
  EXPECT_EQ(rs.reconnects(), 1u);
  EXPECT_EQ(rs.disconnects(), 1u);
  EXPECT_GE(rs.open_failures(), 1u);
  ASSERT_EQ(stamps.size(), 2u);
  EXPECT_LT(stamps[0], stamps[1]);
  // The log shows it: connected, disconnected (with the reason), connected again.
  const auto st = sink.statuses();
  ASSERT_GE(st.size(), 3u);
  EXPECT_EQ(st.front().state, log::DeviceState::Connected);
  EXPECT_NE(st.front().text.find(link.string()), std::string::npos);
  EXPECT_EQ(st[1].state, log::DeviceState::Disconnected);
  EXPECT_TRUE(st[1].text.find("EIO") != std::string::npos || st[1].text.find("end of file") != std::string::npos ||
              st[1].text.find("hang-up") != std::string::npos) << st[1].text;
  EXPECT_EQ(st.back().state, log::DeviceState::Connected);
  EXPECT_GE(st.back().error_count, 2u);  // the loss and at least one failed reopen
  EXPECT_EQ(reporter.status().reconnects, 1u);
  EXPECT_EQ(reporter.status().bytes, 8u);
}

TEST(SerialPty, OpenFailureIsAnErrorNotAThrow) {
  SerialConfig c;
  c.path = "/nonexistent/ttyX";
  SerialPort port(c);
  std::string error;
  EXPECT_FALSE(port.open(error));
  EXPECT_NE(error.find("ENOENT"), std::string::npos) << error;
}

namespace {
struct Listener {
  int fd = -1;
  uint16_t port = 0;
  Listener() {
    fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    listen(fd, 4);
    socklen_t len = sizeof a;
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
  }
  ~Listener() { close(fd); }
};
}  // namespace

TEST(TcpStream, ConnectReadPeerCloseAndRefused) {
  Listener l;
  TcpConfig c;
  c.host = "127.0.0.1";
  c.port = l.port;
  c.line_baud = 4800;  // serial-to-Ethernet converter in front of a 4800 Bd receiver
  TcpStream s(c);
  std::string error;
  ASSERT_TRUE(s.open(error)) << error;
  const int peer = accept(l.fd, nullptr, nullptr);
  ASSERT_GE(peer, 0);
  ASSERT_EQ(write(peer, "abcdef", 6), 6);
  std::byte buf[32];
  ReadResult r = s.read(buf, Duration::from_ms(500));
  ASSERT_EQ(r.status, ReadResult::Status::Data);
  EXPECT_EQ(r.bytes, 6u);
  // 6 bytes × 10 bits / 4800 Bd = 12.5 ms.
  EXPECT_NEAR(static_cast<double>((r.read_return_time - r.first_byte_time).ns()), 12.5e6, 6.0);
  ASSERT_TRUE(s.write(bytes_of("cmd\r\n"), error)) << error;
  close(peer);
  r = s.read(buf, Duration::from_ms(500));
  EXPECT_EQ(r.status, ReadResult::Status::Closed);
  s.close();

  TcpConfig refused = c;
  refused.port = trolley::testing::free_port();
  TcpStream s2(refused);
  EXPECT_FALSE(s2.open(error));
  EXPECT_NE(error.find("ECONNREFUSED"), std::string::npos) << error;
}

TEST(TcpStream, ReconnectsWithBackoffWhenServerReturns) {
  auto l = std::make_unique<Listener>();
  TcpConfig c;
  c.host = "127.0.0.1";
  c.port = l->port;
  TcpStream s(c);
  ReconnectingStream rs(s, {Duration::from_ms(10), Duration::from_ms(40), 2.0});
  std::stop_source stop;
  std::byte buf[64];
  ASSERT_EQ(rs.next(stop.get_token(), buf, Duration::from_ms(10)).kind, StreamEvent::Kind::Connected);
  int peer = accept(l->fd, nullptr, nullptr);
  close(peer);
  StreamEvent ev;
  for (int i = 0; i < 20 && ev.kind != StreamEvent::Kind::Disconnected; ++i)
    ev = rs.next(stop.get_token(), buf, Duration::from_ms(50));
  ASSERT_EQ(ev.kind, StreamEvent::Kind::Disconnected);
  // Server still listening: the reopen succeeds after the back-off.
  ev = rs.next(stop.get_token(), buf, Duration::from_ms(50));
  EXPECT_EQ(ev.kind, StreamEvent::Kind::Connected);
  EXPECT_EQ(rs.reconnects(), 1u);
  // A stop request ends the waiting promptly.
  s.close();
  stop.request_stop();
  EXPECT_EQ(rs.next(stop.get_token(), buf, Duration::from_ms(50)).kind, StreamEvent::Kind::Stopped);
}

// A pty has no UART: TIOCSRS485 and TIOCSSERIAL are refused (ENOTTY) by the pty driver. Asking
// for RS-485 is then a start-up error naming the ioctl; low latency is best effort and reported.
TEST(SerialPty, Rs485RequestedOnPortWithoutSupportFailsLowLatencyIsBestEffort) {
  Pty pty;
  ASSERT_TRUE(pty.open());
  SerialConfig c;
  c.path = pty.slave_path;
  c.baud = 19200;
  c.low_latency = true;
  SerialPort plain(c);
  std::string error;
  ASSERT_TRUE(plain.open(error)) << error;
  EXPECT_FALSE(plain.low_latency_set());
  plain.close();
  c.rs485.enabled = true;
  SerialPort rs(c);
  EXPECT_FALSE(rs.open(error));
  EXPECT_NE(error.find("TIOCSRS485"), std::string::npos) << error;
  EXPECT_FALSE(rs.is_open());
  EXPECT_NE(rs.describe().find("rs485"), std::string::npos);
}

TEST(SerialPty, ExclusiveOpenRefusesASecondOpener) {
  if (geteuid() == 0) GTEST_SKIP() << "root (CAP_SYS_ADMIN) bypasses TIOCEXCL";
  Pty pty;
  ASSERT_TRUE(pty.open());
  SerialConfig c;
  c.path = pty.slave_path;
  SerialPort a(c), b(c);
  std::string error;
  ASSERT_TRUE(a.open(error)) << error;
  EXPECT_FALSE(b.open(error));
  EXPECT_NE(error.find("EBUSY"), std::string::npos) << error;
}
