// PPS sources. Kernel devices do not exist here: the kernel PPS source is tested through its
// ioctl seam (injected time_pps_fetch results), the GPIO source through its event fd (a pipe
// carrying the kernel's struct gpioevent_data layout), the socket source end to end.
#include <gtest/gtest.h>
#include <errno.h>
#include <fcntl.h>
#include <linux/gpio.h>
#include <stddef.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <deque>

#include "timing/pps_gpio.hpp"
#include "timing/pps_kernel.hpp"
#include "timing/pps_socket.hpp"

using namespace trolley;
using namespace trolley::timing;

namespace {
// CLOCK_REALTIME = CLOCK_MONOTONIC + a known offset, so the conversion can be checked exactly
// up to the bracket half-width it reports.
constexpr int64_t kRealMinusMono = 1765000000LL * 1000000000LL + 123456789;
struct OffsetClocks : HostClocks {
  HostTime monotonic() override { return host_now(); }
  UnixTime realtime() override { return UnixTime::from_ns(host_now().ns() + kRealMinusMono); }
};

std::string test_socket_name() { return "@trolley-test-pps-" + std::to_string(::getpid()); }
}  // namespace

TEST(TimingPpsDatagram, LayoutMatchesSpec) {
  PpsDatagram d;
  d.sequence = 0x0102030405060708ULL;
  d.assert_edge = true;
  d.domain = PpsClockDomain::Realtime;
  d.stamp_ns = -2;  // two's complement on the wire
  std::array<std::byte, kPpsDatagramSize> b{};
  encode_pps_datagram(d, b);
  const uint8_t expect[32] = {'T', 'P', 'P', 'S', 1, 1, 2, 0, 8, 7, 6, 5, 4, 3, 2, 1,
                              0xfe, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0, 0, 0, 0, 0};
  for (size_t i = 0; i < 32; ++i) EXPECT_EQ(std::to_integer<uint8_t>(b[i]), expect[i]) << "byte " << i;
  PpsDatagram back;
  ASSERT_EQ(decode_pps_datagram(b, back), PpsDecodeStatus::Ok);
  EXPECT_EQ(back.sequence, d.sequence);
  EXPECT_EQ(back.stamp_ns, -2);
  EXPECT_EQ(back.domain, PpsClockDomain::Realtime);
  EXPECT_TRUE(back.assert_edge);
}

TEST(TimingPpsDatagram, RejectsBadInput) {
  std::array<std::byte, kPpsDatagramSize> b{};
  encode_pps_datagram({}, b);
  PpsDatagram out;
  EXPECT_EQ(decode_pps_datagram(std::span<const std::byte>(b.data(), 31), out), PpsDecodeStatus::WrongSize);
  auto bad = b;
  bad[0] = std::byte{'X'};
  EXPECT_EQ(decode_pps_datagram(bad, out), PpsDecodeStatus::BadMagic);
  bad = b;
  bad[4] = std::byte{2};
  EXPECT_EQ(decode_pps_datagram(bad, out), PpsDecodeStatus::BadVersion);
  bad = b;
  bad[5] = std::byte{7};
  EXPECT_EQ(decode_pps_datagram(bad, out), PpsDecodeStatus::BadEdge);
  bad = b;
  bad[6] = std::byte{0};
  EXPECT_EQ(decode_pps_datagram(bad, out), PpsDecodeStatus::BadDomain);
  bad[6] = std::byte{4};
  EXPECT_EQ(decode_pps_datagram(bad, out), PpsDecodeStatus::BadDomain);
}

TEST(TimingPpsSocket, EndToEndSequenceGapsMalformedAndTimeout) {
  OffsetClocks clocks;
  SocketPpsSource src(test_socket_name(), clocks);
  ASSERT_TRUE(src.ok()) << src.last_error();
  PpsSocketSender tx(test_socket_name());
  ASSERT_TRUE(tx.ok());
  const int64_t t0 = 5000000000;
  ASSERT_TRUE(tx.send({1, true, PpsClockDomain::Monotonic, t0, 0}));
  ASSERT_TRUE(tx.send({1, false, PpsClockDomain::Monotonic, t0 + 100000000, 0}));
  ASSERT_TRUE(tx.send({3, true, PpsClockDomain::Realtime, t0 + 2000000000 + kRealMinusMono, 0}));  // seq 2 missed
  {  // a simulated-domain stamp (already host monotonic)
    PpsDatagram d{4, true, PpsClockDomain::Simulated, t0 + 3000000000, 0};
    ASSERT_TRUE(tx.send(d));
  }
  auto e = src.wait(Duration::from_ms(500));
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->assert_edge);
  EXPECT_EQ(e->source_sequence, 1u);
  EXPECT_EQ(e->t_host.ns(), t0);
  e = src.wait(Duration::from_ms(500));
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->assert_edge);
  e = src.wait(Duration::from_ms(500));
  ASSERT_TRUE(e);
  EXPECT_EQ(e->source_sequence, 3u);
  EXPECT_EQ(e->domain, PpsClockDomain::Realtime);
  EXPECT_LE(std::llabs(e->t_host.ns() - (t0 + 2000000000)), e->conversion_uncertainty.ns());
  EXPECT_LT(e->conversion_uncertainty, Duration::from_ms(1));
  e = src.wait(Duration::from_ms(500));
  ASSERT_TRUE(e);
  EXPECT_EQ(e->domain, PpsClockDomain::Simulated);
  EXPECT_EQ(e->t_host.ns(), t0 + 3000000000);
  EXPECT_EQ(src.stats().missed_edges, 1u);

  // Garbage datagram: counted as malformed, then the wait times out.
  {
    const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    const std::string n = test_socket_name();
    std::memcpy(a.sun_path + 1, n.data() + 1, n.size() - 1);
    const char junk[5] = {'h', 'e', 'l', 'l', 'o'};
    ASSERT_EQ(::sendto(fd, junk, sizeof junk, 0, reinterpret_cast<sockaddr*>(&a),
                       static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + n.size())),
              5);
    ::close(fd);
  }
  const HostTime before = host_now();
  EXPECT_FALSE(src.wait(Duration::from_ms(50)));
  EXPECT_GE(host_now() - before, Duration::from_ms(45));
  EXPECT_EQ(src.stats().malformed, 1u);
  EXPECT_EQ(src.stats().edges, 4u);
  EXPECT_EQ(src.stats().timeouts, 1u);
}

namespace {
// Injected time_pps_fetch results: each fetch pops one result or reports ETIMEDOUT.
struct FakeKernelPps : PpsKernelApi {
  std::deque<std::pair<int, PpsFetchResult>>* script;
  int fetch(Duration, PpsFetchResult& out) override {
    if (script->empty()) return ETIMEDOUT;
    auto [err, r] = script->front();
    script->pop_front();
    if (err == 0) out = r;
    return err;
  }
};
UnixTime rt(int64_t mono_ns) { return UnixTime::from_ns(mono_ns + kRealMinusMono); }
}  // namespace

TEST(TimingPpsKernel, ThroughIoctlSeam) {
  std::deque<std::pair<int, PpsFetchResult>> script;
  const int64_t s = 1000000000;
  script.push_back({0, {41, 40, rt(10 * s), rt(9 * s + s / 10)}});
  script.push_back({EINTR, {}});
  script.push_back({0, {42, 40, rt(11 * s), rt(9 * s + s / 10)}});
  script.push_back({0, {42, 42, rt(11 * s), rt(11 * s + s / 10)}});   // clear 41 missed
  script.push_back({0, {45, 43, rt(14 * s), rt(12 * s + s / 10)}});   // asserts 43, 44 missed
  script.push_back({EIO, {}});
  auto api = std::make_unique<FakeKernelPps>();
  api->script = &script;
  OffsetClocks clocks;
  KernelPpsSource src(std::move(api), /*report_clear=*/true, clocks);

  auto check = [&](std::optional<PpsEdge> e, uint64_t seq, bool assert_edge, int64_t mono_ns) {
    ASSERT_TRUE(e);
    EXPECT_EQ(e->source_sequence, seq);
    EXPECT_EQ(e->assert_edge, assert_edge);
    EXPECT_EQ(e->domain, PpsClockDomain::Realtime);
    EXPECT_EQ(e->raw_stamp_ns, mono_ns + kRealMinusMono);
    EXPECT_LE(std::llabs(e->t_host.ns() - mono_ns), e->conversion_uncertainty.ns());
  };
  // First fetch: only the fresher edge is new (the clear edge 40 is from before the start).
  check(src.wait(Duration::from_s(2)), 41, true, 10 * s);
  check(src.wait(Duration::from_s(2)), 42, true, 11 * s);  // after EINTR, retried
  check(src.wait(Duration::from_s(2)), 42, false, 11 * s + s / 10);
  check(src.wait(Duration::from_s(2)), 43, false, 12 * s + s / 10);
  check(src.wait(Duration::from_s(2)), 45, true, 14 * s);
  EXPECT_FALSE(src.wait(Duration::from_s(2)));  // EIO
  EXPECT_NE(src.last_error().find("time_pps_fetch"), std::string::npos);
  EXPECT_FALSE(src.wait(Duration::from_ms(1)));  // ETIMEDOUT
  EXPECT_EQ(src.stats().edges, 5u);
  EXPECT_EQ(src.stats().missed_edges, 3u);  // clear 41, asserts 43 and 44
  EXPECT_EQ(src.stats().errors, 1u);
  EXPECT_EQ(src.stats().timeouts, 1u);
}

TEST(TimingPpsKernel, OpenMissingDeviceFailsWithReason) {
  std::string err;
  EXPECT_EQ(open_kernel_pps("/nonexistent/pps0", false, err), nullptr);
  EXPECT_NE(err.find("/nonexistent/pps0: open"), std::string::npos) << err;
}

namespace {
struct Pipe {
  int r = -1, w = -1;
  Pipe() {
    int fds[2];
    EXPECT_EQ(::pipe2(fds, O_CLOEXEC), 0);
    r = fds[0];
    w = fds[1];
  }
  ~Pipe() {
    if (r >= 0) ::close(r);
    if (w >= 0) ::close(w);
  }
  void event(uint64_t t_ns, uint32_t id) {
    gpioevent_data ev{};
    ev.timestamp = t_ns;
    ev.id = id;
    ASSERT_EQ(::write(w, &ev, sizeof ev), static_cast<ssize_t>(sizeof ev));
  }
};
constexpr uint32_t kRise = GPIOEVENT_EVENT_RISING_EDGE, kFall = GPIOEVENT_EVENT_FALLING_EDGE;
constexpr uint64_t kMs = 1000000;
}  // namespace

TEST(TimingPpsGpio, EventFdSeamBothEdgesWidthChecked) {
  Pipe p;
  GpioPpsConfig cfg;  // rising = assert, both edges, width 1..500 ms
  GpioPpsSource src(p.r, cfg);
  p.event(1000 * kMs, kRise);
  p.event(1100 * kMs, kFall);  // 100 ms pulse: valid
  // A partial struct write followed by the rest (the fd is a byte stream for the seam).
  {
    gpioevent_data ev{};
    ev.timestamp = 2000 * kMs;
    ev.id = kRise;
    ASSERT_EQ(::write(p.w, &ev, 5), 5);
    ASSERT_EQ(::write(p.w, reinterpret_cast<char*>(&ev) + 5, sizeof ev - 5), static_cast<ssize_t>(sizeof ev - 5));
  }
  p.event(2100 * kMs, kFall);
  p.event(3000 * kMs, kRise);
  p.event(3900 * kMs, kFall);  // 900 ms "pulse": rejected
  auto e = src.wait(Duration::from_ms(200));
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->assert_edge);
  EXPECT_EQ(e->t_host.ns(), static_cast<int64_t>(1000 * kMs));
  EXPECT_EQ(e->source_sequence, 1u);
  e = src.wait(Duration::from_ms(200));
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->assert_edge);
  EXPECT_EQ(e->t_host.ns(), static_cast<int64_t>(1100 * kMs));
  e = src.wait(Duration::from_ms(200));
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->assert_edge);
  EXPECT_EQ(e->t_host.ns(), static_cast<int64_t>(2000 * kMs));
  e = src.wait(Duration::from_ms(200));
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->assert_edge);
  e = src.wait(Duration::from_ms(200));  // the 3000 ms assert is rejected; its clear edge comes
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->assert_edge);
  EXPECT_EQ(e->t_host.ns(), static_cast<int64_t>(3900 * kMs));
  EXPECT_EQ(src.stats().rejected_width, 1u);
  EXPECT_FALSE(src.wait(Duration::from_ms(20)));
  EXPECT_EQ(src.stats().timeouts, 1u);
}

TEST(TimingPpsGpio, WrongPolarityIsRejectedByWidth) {
  // The receiver's pulse is active-high 100 ms, but the line is configured assert = falling:
  // the "pulse" then measures 900 ms and every assert edge is rejected, none passes silently.
  Pipe p;
  GpioPpsConfig cfg;
  cfg.assert_rising = false;
  cfg.width_max = Duration::from_ms(300);
  GpioPpsSource src(p.r, cfg);
  for (uint64_t k = 1; k <= 4; ++k) {
    p.event(k * 1000 * kMs, kRise);
    p.event(k * 1000 * kMs + 100 * kMs, kFall);
  }
  int asserts = 0;
  while (auto e = src.wait(Duration::from_ms(20))) asserts += e->assert_edge ? 1 : 0;
  EXPECT_EQ(asserts, 0);
  EXPECT_EQ(src.stats().rejected_width, 3u);  // falls at 1.1, 2.1, 3.1 s each answered by a rise 0.9 s later
}

TEST(TimingPpsGpio, SingleEdgeModeAndBadIds) {
  Pipe p;
  GpioPpsConfig cfg;
  cfg.both_edges = false;
  cfg.domain = PpsClockDomain::Realtime;  // old kernel: stamps in CLOCK_REALTIME
  OffsetClocks clocks;
  GpioPpsSource src(p.r, cfg, nullptr, clocks);
  p.event(7, 9);  // unknown id
  p.event(static_cast<uint64_t>(kRealMinusMono) + 5000 * kMs, kRise);
  auto e = src.wait(Duration::from_ms(200));
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->assert_edge);
  EXPECT_LE(std::llabs(e->t_host.ns() - static_cast<int64_t>(5000 * kMs)), e->conversion_uncertainty.ns());
  EXPECT_EQ(src.stats().malformed, 1u);
  ::close(p.w);
  p.w = -1;
  EXPECT_FALSE(src.wait(Duration::from_ms(200)));  // EOF is an error, reported
  EXPECT_EQ(src.stats().errors, 1u);
}
