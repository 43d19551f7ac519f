// Devices mode driven by the real generator (config/scenarios/short-gps.toml, first ~3 s):
// pyserial, pymodbus and a Python PPS receiver read all three devices at once, and what they
// read is compared with a second, identical generator (same scenario, seed and host origin:
// the generator is deterministic), not with anything the player reports.
#include <gtest/gtest.h>

#include <map>

#include "helpers.hpp"

namespace trolley::sim::devices::test {
namespace {

using nlohmann::json;

TEST(SimDevicesScenario, ShortGpsPlaysNmeaModbusAndPpsAsTheGeneratorSays) {
  std::string error;
  auto sc = load_scenario(source_path("config/scenarios/short-gps.toml"), error);
  ASSERT_TRUE(sc.has_value()) << error;
  // A Modbus exception window from scenario keys (faults.modbus_exceptions), 1.2 s .. 2.0 s.
  Faults::Window w;
  w.device = kDeviceAdc;
  w.t_s = 1.2;
  w.duration_s = 0.8;
  w.code = 6;  // server busy
  sc->faults.modbus_exceptions.push_back(w);
  const uint64_t seed = 7;

  TempDir dir;
  DevicesOptions o = options_from_scenario(*sc);
  o.gps_link = dir / "gps";
  o.modbus_port = 0;
  o.pps_socket = dir / "pps.sock";
  DeviceSet dev(o);
  ASSERT_TRUE(dev.open(error)) << error;
  EXPECT_EQ(dev.options().gps_baud, sc->gps.baud);

  const double seconds = 4.2;  // of reading; the scenario starts 1 s into it
  PythonClient pps("pps_receive.py", {o.pps_socket, std::to_string(seconds)});
  PythonClient ser("serial_read.py", {o.gps_link, std::to_string(sc->gps.baud), std::to_string(seconds)});
  PythonClient mb("modbus_poll.py", {std::to_string(dev.modbus_port()), std::to_string(seconds)});
  json j;
  ASSERT_TRUE(pps.next(j));
  ASSERT_TRUE(ser.next(j));
  ASSERT_TRUE(mb.next(j));

  // 1 s lead: building the generator and its first events is slow in sanitizer builds.
  const HostTime origin = host_now() + Duration::from_ms(1000);
  auto source = make_simulation_source(*sc, seed, origin);
  PlayStats st;
  std::jthread player([&](std::stop_token stop) { st = play(*source, dev, stop); });

  const auto serial_lines = ser.rest();
  const auto reads = mb.rest();
  const auto edges = pps.rest();
  EXPECT_EQ(ser.wait(), 0);
  EXPECT_EQ(mb.wait(), 0);
  EXPECT_EQ(pps.wait(), 0);
  player.request_stop();
  player.join();
  const int64_t res = resolution_ns(st);
  EXPECT_LT(res, 100'000'000) << "player more than 0.1 s late: the machine is overloaded";

  // The reference: the same generator again, up to the end of the reading.
  Simulation ref(*sc, seed, origin);
  // (every reader has ended by origin + seconds: they started before origin)
  const HostTime until = origin + Duration::from_seconds(seconds);
  std::vector<NmeaOut> nmea_ref;
  std::vector<PpsOut> pps_ref;
  std::vector<State> adc_ref, odo_ref;
  HostTime exc_on, exc_off;
  Event ev;
  while (ref.next(ev) && event_time(ev) < until) {
    if (auto* n = std::get_if<NmeaOut>(&ev)) nmea_ref.push_back(*n);
    if (auto* p = std::get_if<PpsOut>(&ev)) pps_ref.push_back(*p);
    if (auto* a = std::get_if<AdcOut>(&ev)) {
      State s{a->t_host, {}};
      for (double v : a->volts) s.values.push_back(readme_counts(v));
      adc_ref.push_back(s);
    }
    if (auto* od = std::get_if<OdoOut>(&ev)) {
      odo_ref.push_back(State{od->t_host, {od->counts[0].forward & 0xFFFFFFFFu,
                                           od->counts[0].backward & 0xFFFFFFFFu,
                                           od->counts[1].forward & 0xFFFFFFFFu,
                                           od->counts[1].backward & 0xFFFFFFFFu}});
    }
    if (auto* f = std::get_if<DeviceFault>(&ev)) {
      if (f->kind == FaultKind::ModbusExceptionStart) exc_on = f->t_host;
      if (f->kind == FaultKind::ModbusExceptionEnd) exc_off = f->t_host;
    }
  }
  ASSERT_GT(exc_on.ns(), 0) << "the scenario key did not become a DeviceFault";
  ASSERT_GT(exc_off, exc_on);

  // NMEA: every line valid, and exactly the generator's sentences in order, up to the last
  // line the reader saw (short-gps has no byte faults configured).
  std::vector<std::string> expected_lines;
  for (const auto& n : nmea_ref) {
    size_t pos = 0;
    while (pos < n.bytes.size()) {
      const size_t e = n.bytes.find('\n', pos);
      if (e == std::string::npos) break;
      expected_lines.push_back(n.bytes.substr(pos, e + 1 - pos));
      pos = e + 1;
    }
  }
  std::vector<std::string> got;
  std::vector<int64_t> gga_t;
  for (const auto& l : serial_lines) {
    if (l.value("type", "") != "line") continue;
    const std::string text = l["text"].get<std::string>();
    EXPECT_TRUE(l["checksum_ok"].get<bool>()) << text;
    got.push_back(text + "\r\n");
    if (text.size() > 6 && text.compare(3, 3, "GGA") == 0) gga_t.push_back(l["t_end_ns"].get<int64_t>());
  }
  ASSERT_GE(got.size(), 10u) << "fewer than two epochs of NMEA in 3.2 s";
  ASSERT_LE(got.size(), expected_lines.size());
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], expected_lines[i]) << i;
  // Sentence rate: one GGA per epoch at [gps] rate_hz; consecutive GGA arrivals differ by one
  // period up to the configured sentence-delay jitter (10 ms) and reader scheduling (0.15 s).
  ASSERT_GE(gga_t.size(), 2u);
  for (size_t i = 1; i < gga_t.size(); ++i)
    EXPECT_NEAR(static_cast<double>(gga_t[i] - gga_t[i - 1]) * 1e-9, 1.0 / sc->gps.rate_hz, 0.16);

  // Modbus: values as generated, and the scenario's exception window with code 6.
  int adc_ok = 0, odo_ok = 0, exc = 0;
  for (const auto& r : reads) {
    SCOPED_TRACE(r.dump());
    const int64_t t0 = r["t0_ns"].get<int64_t>(), t1 = r["t1_ns"].get<int64_t>();
    if (r["fc"].get<int>() == 4) {
      if (t0 > exc_on.ns() + res && t1 < exc_off.ns()) {
        ASSERT_TRUE(r.contains("exception"));
        EXPECT_EQ(r["exception"].get<int>(), 6);
        ++exc;
      } else if (t1 < exc_on.ns() || t0 > exc_off.ns() + res) {
        ASSERT_TRUE(r.contains("regs"));
        EXPECT_TRUE(current_between(adc_ref, std::vector<uint64_t>(8, 32768), t0, t1,
                                    to_u64(r["regs"]), res));
        ++adc_ok;
      }
    } else {
      ASSERT_TRUE(r.contains("counters"));
      EXPECT_TRUE(current_between(odo_ref, std::vector<uint64_t>(4, 0), t0, t1,
                                  to_u64(r["counters"]), res));
      ++odo_ok;
    }
  }
  // Minimums that hold on a loaded machine (about a third of the idle counts).
  EXPECT_GE(adc_ok, 10);
  EXPECT_GE(odo_ok, 10);
  EXPECT_GE(exc, 3);

  // PPS: the generator's edges, stamped with their edge times, sequences increasing.
  ASSERT_GE(edges.size(), 3u);
  ASSERT_LE(edges.size(), pps_ref.size());
  for (size_t i = 0; i < edges.size(); ++i) {
    EXPECT_EQ(edges[i]["stamp_ns"].get<int64_t>(), pps_ref[i].t_host_edge.ns());
    EXPECT_EQ(edges[i]["sequence"].get<uint64_t>(), pps_ref[i].sequence);
    if (i > 0) {
      EXPECT_GT(edges[i]["sequence"].get<uint64_t>(), edges[i - 1]["sequence"].get<uint64_t>());
    }
  }
}

}  // namespace
}  // namespace trolley::sim::devices::test
