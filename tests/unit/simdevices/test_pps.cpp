// PPS datagrams on the simulated PPS socket, received and decoded by a Python receiver written
// from the layout documented in timing/pps_socket.hpp (struct.unpack, not the project's codec).
#include <gtest/gtest.h>

#include "helpers.hpp"

namespace trolley::sim::devices::test {
namespace {

using nlohmann::json;

DevicesOptions options(const TempDir& dir, const std::string& sock) {
  DevicesOptions o;
  o.gps_link = dir / "gps";
  o.modbus_port = 0;
  o.pps_socket = dir / sock;
  return o;
}

TEST(SimDevicesPps, DatagramsCarryEdgeTimeWithIncreasingSequenceAndHonourDisappear) {
  TempDir dir;
  const DevicesOptions o = options(dir, "pps.sock");
  DeviceSet dev(o);
  std::string error;
  ASSERT_TRUE(dev.open(error)) << error;

  PythonClient py("pps_receive.py", {o.pps_socket, "2.4"});
  json j;
  ASSERT_TRUE(py.next(j));
  ASSERT_TRUE(j.value("ready", false));

  const HostTime origin = host_now() + Duration::from_ms(100);
  std::vector<Event> events;
  std::vector<PpsOut> expected;
  for (int k = 0; k < 10; ++k) {
    PpsOut p;
    p.t_host_edge = origin + Duration::from_ms(100 + 200 * k);
    p.t_gps = GpsTime::from_ns((int64_t{1'400'000'000} + k) * 1'000'000'000);
    p.sequence = static_cast<uint64_t>(k + 1);
    if (k == 5) events.push_back(DeviceFault{origin + Duration::from_ms(1050), kDevicePps, FaultKind::Disappear, 0});
    if (k == 7) events.push_back(DeviceFault{origin + Duration::from_ms(1450), kDevicePps, FaultKind::Return, 0});
    events.push_back(p);
    if (k != 5 && k != 6) expected.push_back(p);  // edges at 1.1 s and 1.3 s fall in the window
  }
  PlayerThread player(events, dev);
  const auto got = py.rest();
  EXPECT_EQ(py.wait(), 0);
  const PlayStats st = player.join();
  EXPECT_EQ(st.pps_sent, 8u);
  EXPECT_EQ(st.pps_suppressed, 2u);

  ASSERT_EQ(got.size(), expected.size());
  uint64_t last_seq = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE(got[i].dump());
    EXPECT_EQ(got[i]["size"].get<int>(), 32);
    EXPECT_EQ(got[i]["magic"].get<std::string>(), "TPPS");
    EXPECT_EQ(got[i]["version"].get<int>(), 1);
    EXPECT_EQ(got[i]["edge"].get<int>(), 1);     // assert
    EXPECT_EQ(got[i]["domain"].get<int>(), 3);   // simulated = host CLOCK_MONOTONIC
    const uint64_t seq = got[i]["sequence"].get<uint64_t>();
    EXPECT_GT(seq, last_seq);
    last_seq = seq;
    EXPECT_EQ(seq, expected[i].sequence);
    // The stamp is the edge itself, exactly; the datagram leaves at or after the edge and
    // arrives within 100 ms (scheduling on a loaded shared machine) - latency does not enter.
    const int64_t stamp = got[i]["stamp_ns"].get<int64_t>();
    EXPECT_EQ(stamp, expected[i].t_host_edge.ns());
    const int64_t recv = got[i]["t_recv_ns"].get<int64_t>();
    EXPECT_GE(recv, stamp);
    EXPECT_LT(recv - stamp, 100'000'000);
  }
}

TEST(SimDevicesPps, NoReceiverCountsUndelivered) {
  TempDir dir;
  DeviceSet dev(options(dir, "nobody.sock"));
  std::string error;
  ASSERT_TRUE(dev.open(error)) << error;
  const HostTime origin = host_now() + Duration::from_ms(20);
  std::vector<Event> events{PpsOut{origin, GpsTime::from_ns(0), 1, true},
                            PpsOut{origin + Duration::from_ms(10), GpsTime::from_ns(0), 2, true}};
  PlayerThread player(events, dev);
  const PlayStats st = player.join();
  EXPECT_EQ(st.pps_sent, 0u);
  EXPECT_EQ(st.pps_undelivered, 2u);
}

}  // namespace
}  // namespace trolley::sim::devices::test
