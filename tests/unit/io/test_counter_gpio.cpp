// Counter chardev and GPIO line events through their fd seams: pipes carrying the kernel's own
// structs (struct counter_event from <linux/counter.h>, struct gpioevent_data from
// <linux/gpio.h>); no counter or GPIO hardware here. GPIO events are parsed by libgpiod 1.6.
#include <gtest/gtest.h>
#include <linux/counter.h>
#include <linux/gpio.h>
#include <unistd.h>

#include <cstring>

#include "drivers/io/counter.hpp"
#include "drivers/io/gpio.hpp"
#include "drivers/io/quadrature.hpp"

using namespace trolley;
using namespace trolley::io;

namespace {
counter_event kernel_event(uint64_t ts, uint64_t value, uint8_t parent, uint8_t event, uint8_t status = 0) {
  counter_event e;
  std::memset(&e, 0, sizeof e);  // padding byte too: the kernel's copy is zero-filled
  e.timestamp = ts;
  e.value = value;
  e.watch.component.type = COUNTER_COMPONENT_COUNT;
  e.watch.component.scope = COUNTER_SCOPE_COUNT;
  e.watch.component.parent = parent;
  e.watch.component.id = 0;
  e.watch.event = event;
  e.watch.channel = 1;
  e.status = status;
  return e;
}
}  // namespace

TEST(CounterFdSeam, DecodesKernelCounterEventsFromAPipe) {
  int p[2];
  ASSERT_EQ(pipe(p), 0);
  CounterDevice dev;
  dev.attach(p[0]);
  const counter_event evs[] = {kernel_event(1000000001, 42, 0, COUNTER_EVENT_CHANGE_OF_STATE),
                               kernel_event(1000000002, 0xFFFFFFFFull, 1, COUNTER_EVENT_OVERFLOW_UNDERFLOW, 5)};
  // First event and a half, then the rest: partial events are kept across reads.
  const auto* raw = reinterpret_cast<const char*>(evs);
  ASSERT_EQ(write(p[1], raw, sizeof evs[0] + 10), static_cast<ssize_t>(sizeof evs[0] + 10));
  CounterEvent out[4];
  size_t n = 0;
  std::string error;
  ASSERT_EQ(dev.read(out, n, Duration::from_ms(500), error), CounterDevice::Status::Events) << error;
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(out[0].timestamp.ns(), 1000000001);
  EXPECT_EQ(out[0].value, 42u);
  EXPECT_EQ(out[0].watch.component_type, counter_abi::kComponentCount);
  EXPECT_EQ(out[0].watch.component_scope, counter_abi::kScopeCount);
  EXPECT_EQ(out[0].watch.component_parent, 0);
  EXPECT_EQ(out[0].watch.event, counter_abi::kEventChangeOfState);
  EXPECT_EQ(out[0].watch.channel, 1);
  ASSERT_EQ(write(p[1], raw + sizeof evs[0] + 10, sizeof evs[1] - 10), static_cast<ssize_t>(sizeof evs[1] - 10));
  ASSERT_EQ(dev.read(out, n, Duration::from_ms(500), error), CounterDevice::Status::Events) << error;
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(out[0].value, 0xFFFFFFFFull);
  EXPECT_EQ(out[0].watch.component_parent, 1);
  EXPECT_EQ(out[0].watch.event, counter_abi::kEventOverflowUnderflow);
  EXPECT_EQ(out[0].status, 5);
  // Our encoder produces the kernel's bytes exactly.
  CounterEvent mine;
  mine.timestamp = HostTime::from_ns(1000000001);
  mine.value = 42;
  mine.watch.event = counter_abi::kEventChangeOfState;
  mine.watch.channel = 1;
  std::array<std::byte, kCounterEventSize> enc;
  encode_counter_event(mine, enc);
  EXPECT_EQ(std::memcmp(enc.data(), &evs[0], kCounterEventSize), 0);
  close(p[1]);
  EXPECT_EQ(dev.read(out, n, Duration::from_ms(500), error), CounterDevice::Status::Closed);
}

TEST(Quadrature, FourCountsPerCycleBothDirectionsAndMissedEdges) {
  QuadratureDecoder d;
  d.set_levels(false, false);
  // Forward: A leads B: A↑ B↑ A↓ B↓ = one cycle, four counts.
  for (int cycle = 0; cycle < 3; ++cycle) {
    EXPECT_EQ(d.edge(0, true), 1);
    EXPECT_EQ(d.edge(1, true), 1);
    EXPECT_EQ(d.edge(0, false), 1);
    EXPECT_EQ(d.edge(1, false), 1);
  }
  EXPECT_EQ(d.forward(), 12u);
  // Backward: B leads A.
  EXPECT_EQ(d.edge(1, true), -1);
  EXPECT_EQ(d.edge(0, true), -1);
  EXPECT_EQ(d.edge(1, false), -1);
  EXPECT_EQ(d.edge(0, false), -1);
  EXPECT_EQ(d.backward(), 4u);
  // Reversal in mid-cycle: A↑ (fwd) then A↓ (back).
  EXPECT_EQ(d.edge(0, true), 1);
  EXPECT_EQ(d.edge(0, false), -1);
  // A "rising" edge on a line that is already high: its falling edge was lost.
  EXPECT_EQ(d.edge(0, true), 1);
  EXPECT_EQ(d.edge(0, true), 0);
  EXPECT_EQ(d.missed(), 1u);
  EXPECT_EQ(d.forward(), 14u);
  EXPECT_EQ(d.backward(), 5u);
}

TEST(GpioFdSeam, LibgpiodParsesKernelEventsAndLinesMergeByTimestamp) {
  int a[2], b[2];
  ASSERT_EQ(pipe(a), 0);
  ASSERT_EQ(pipe(b), 0);
  auto put = [](int fd, uint64_t ts, uint32_t id) {
    gpioevent_data e{};
    e.timestamp = ts;
    e.id = id;
    ASSERT_EQ(write(fd, &e, sizeof e), static_cast<ssize_t>(sizeof e));
  };
  put(a[1], 5'000'000'100, GPIOEVENT_EVENT_RISING_EDGE);
  put(a[1], 5'000'000'300, GPIOEVENT_EVENT_FALLING_EDGE);
  put(b[1], 5'000'000'200, GPIOEVENT_EVENT_RISING_EDGE);
  put(b[1], 5'000'000'400, GPIOEVENT_EVENT_FALLING_EDGE);
  GpioLines lines;
  const int fds[] = {a[0], b[0]};
  lines.attach(fds);
  std::vector<GpioEdge> edges;
  std::string error;
  ASSERT_EQ(lines.read(edges, Duration::from_ms(500), error), GpioLines::Status::Events) << error;
  ASSERT_EQ(edges.size(), 4u);
  EXPECT_EQ(edges[0].timestamp.ns(), 5'000'000'100);
  EXPECT_EQ(edges[0].line, 0);
  EXPECT_TRUE(edges[0].rising);
  EXPECT_EQ(edges[1].line, 1);
  EXPECT_TRUE(edges[1].rising);
  EXPECT_EQ(edges[2].line, 0);
  EXPECT_FALSE(edges[2].rising);
  EXPECT_EQ(edges[3].timestamp.ns(), 5'000'000'400);
  QuadratureDecoder d;
  for (const auto& e : edges) d.edge(e.line, e.rising);
  EXPECT_EQ(d.forward(), 4u);  // A↑ B↑ A↓ B↓ after merging
  EXPECT_EQ(lines.read(edges, Duration::from_ms(20), error), GpioLines::Status::Timeout);
  close(a[1]);
  close(b[1]);
}
