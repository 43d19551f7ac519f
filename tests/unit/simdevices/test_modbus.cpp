// The Modbus TCP server, polled by pymodbus 3.0 (Debian python3-pymodbus). Expected register
// values are computed here from drivers/adc/README.md and drivers/odometer/README.md; a read
// must return the generator's state at some instant between sending the request and receiving
// the answer (widened by the player's scheduling resolution).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "helpers.hpp"

namespace trolley::sim::devices::test {
namespace {

using nlohmann::json;

struct Scripted {
  std::vector<Event> events;
  std::vector<State> adc, counters;
};

/// ADC frames at 50 Hz and counter samples at 20 Hz over `seconds`; the left forward counter
/// starts 3000 counts below 2^32, so it wraps after ~8 samples.
Scripted script(HostTime origin, double seconds) {
  Scripted s;
  const int64_t end_ms = static_cast<int64_t>(seconds * 1000);
  for (int64_t ms = 0; ms <= end_ms; ms += 10) {
    const HostTime t = origin + Duration::from_ms(ms);
    if (ms % 20 == 0) {
      AdcOut a{t, {}};
      State st{t, {}};
      const double k = static_cast<double>(ms / 20);
      for (size_t ch = 0; ch < 8; ++ch) {
        const double c = static_cast<double>(ch);
        a.volts[ch] = -4.2 + 1.1 * c + 0.3 * std::sin(0.7 * k + c);
        st.values.push_back(readme_counts(a.volts[ch]));
      }
      s.events.push_back(a);
      s.adc.push_back(st);
    }
    if (ms % 50 == 0) {
      const uint64_t k = static_cast<uint64_t>(ms / 50);
      OdoOut o{t, {}};
      o.counts[0] = {(uint64_t{1} << 32) - 3000 + 397 * k, 3 * k};
      o.counts[1] = {1000 * k + 7, k / 2};
      s.events.push_back(o);
      s.counters.push_back(State{t, {o.counts[0].forward & 0xFFFFFFFFu, o.counts[0].backward,
                                     o.counts[1].forward, o.counts[1].backward}});
    }
  }
  return s;
}

void insert_fault(std::vector<Event>& events, DeviceFault f) {
  auto it = events.begin();
  while (it != events.end() && event_time(*it) <= f.t_host) ++it;
  events.insert(it, f);
}

DevicesOptions options(const TempDir& dir) {
  DevicesOptions o;
  o.gps_link = dir / "gps";
  o.modbus_port = 0;
  o.pps_socket = dir / "pps.sock";
  return o;
}

TEST(SimDevicesModbus, PymodbusReadsGeneratorValuesAndSeesInjectedExceptionAndTimeout) {
  TempDir dir;
  DeviceSet dev(options(dir));
  std::string error;
  ASSERT_TRUE(dev.open(error)) << error;
  ASSERT_NE(dev.modbus_port(), 0);

  PythonClient py("modbus_poll.py", {std::to_string(dev.modbus_port()), "3.0"});
  json j;
  ASSERT_TRUE(py.next(j));
  ASSERT_TRUE(j.value("ready", false));

  const HostTime origin = host_now() + Duration::from_ms(100);
  Scripted s = script(origin, 2.8);
  // Windows long against pymodbus' 0.25 s response timeout, so several requests fall wholly
  // inside (after a timeout pymodbus reconnects, and its next answers take up to 0.25 s too).
  const HostTime exc_on = origin + Duration::from_ms(600), exc_off = origin + Duration::from_ms(1000);
  const HostTime to_on = origin + Duration::from_ms(1300), to_off = origin + Duration::from_ms(2500);
  insert_fault(s.events, DeviceFault{exc_on, kDeviceAdc, FaultKind::ModbusExceptionStart, 4});
  insert_fault(s.events, DeviceFault{exc_off, kDeviceAdc, FaultKind::ModbusExceptionEnd, 0});
  insert_fault(s.events, DeviceFault{to_on, kDeviceOdometer, FaultKind::ModbusTimeoutStart, 0});
  insert_fault(s.events, DeviceFault{to_off, kDeviceOdometer, FaultKind::ModbusTimeoutEnd, 0});
  PlayerThread player(s.events, dev);
  const auto reads = py.rest();
  EXPECT_EQ(py.wait(), 0);
  const int64_t res = resolution_ns(player.join());
  EXPECT_LT(res, 100'000'000) << "player more than 0.1 s late: the machine is overloaded";

  const std::vector<uint64_t> adc_initial(8, 32768);  // mid-scale before the first frame
  const std::vector<uint64_t> counters_initial(4, 0);
  auto inside = [res](const json& r, HostTime a, HostTime b) {  // request wholly inside [a, b]
    return r["t0_ns"].get<int64_t>() > a.ns() + res && r["t1_ns"].get<int64_t>() < b.ns();
  };
  auto outside = [res](const json& r, HostTime a, HostTime b) {  // wholly before a or after b
    return r["t1_ns"].get<int64_t>() < a.ns() || r["t0_ns"].get<int64_t>() > b.ns() + res;
  };
  int adc_ok = 0, counter_ok = 0, exceptions = 0, timeouts = 0, wrapped = 0;
  for (const auto& r : reads) {
    SCOPED_TRACE(r.dump());
    const int fc = r["fc"].get<int>();
    const int64_t t0 = r["t0_ns"].get<int64_t>(), t1 = r["t1_ns"].get<int64_t>();
    if (fc == 4) {
      if (inside(r, exc_on, exc_off)) {
        ASSERT_TRUE(r.contains("exception"));
        EXPECT_EQ(r["exception"].get<int>(), 4);  // server device failure, as scheduled
        ++exceptions;
      } else if (outside(r, exc_on, exc_off)) {
        ASSERT_TRUE(r.contains("regs"));
        EXPECT_TRUE(current_between(s.adc, adc_initial, t0, t1, to_u64(r["regs"]), res));
        ++adc_ok;
      }
    } else {
      ASSERT_EQ(fc, 3);
      if (inside(r, to_on, to_off)) {
        EXPECT_TRUE(r.contains("error"));  // no answer within pymodbus' 0.25 s timeout
        EXPECT_GE(t1 - t0, 200'000'000);
        ++timeouts;
      } else if (outside(r, to_on - Duration::from_ms(300), to_off)) {
        // (a request up to 0.25 s before the window may still be waiting when it opens)
        ASSERT_TRUE(r.contains("counters"));
        const auto got = to_u64(r["counters"]);
        EXPECT_TRUE(current_between(s.counters, counters_initial, t0, t1, got, res));
        if (got[0] < 100000) ++wrapped;
        ++counter_ok;
      }
    }
  }
  // Not vacuous: pymodbus polls every ~20 ms (+ round trips, + 0.25 s per timeout), so an idle
  // machine gives ~3x these counts; the minimums hold on a heavily loaded one too.
  EXPECT_GE(adc_ok, 10);
  EXPECT_GE(counter_ok, 10);
  EXPECT_GE(exceptions, 3);
  EXPECT_GE(timeouts, 2);
  EXPECT_GE(wrapped, 3);  // the 2^32 wrap was read
}

TEST(SimDevicesModbus, SeparateCounterPortAndAdcDisappearRefusesConnections) {
  TempDir dir;
  DevicesOptions o = options(dir);
  // A free port for the counters: let the kernel pick one, then release it.
  {
    DeviceSet p(options(dir));
    std::string e;
    ASSERT_TRUE(p.open(e)) << e;
    o.odometer_port = p.modbus_port();
  }
  DeviceSet dev(o);
  std::string error;
  ASSERT_TRUE(dev.open(error)) << error;
  ASSERT_NE(dev.modbus_port(), dev.odometer_port());

  PythonClient py("modbus_poll.py",
                  {std::to_string(dev.modbus_port()), "1.6", std::to_string(dev.odometer_port())});
  json j;
  ASSERT_TRUE(py.next(j));
  const HostTime origin = host_now() + Duration::from_ms(100);
  Scripted s = script(origin, 1.4);
  const HostTime gone = origin + Duration::from_ms(500), back = origin + Duration::from_ms(1000);
  insert_fault(s.events, DeviceFault{gone, kDeviceAdc, FaultKind::Disappear, 0});
  insert_fault(s.events, DeviceFault{back, kDeviceAdc, FaultKind::Return, 0});
  PlayerThread player(s.events, dev);
  const auto reads = py.rest();
  EXPECT_EQ(py.wait(), 0);
  const int64_t res = resolution_ns(player.join());

  int adc_before = 0, adc_refused = 0, adc_after = 0, counters_ok = 0;
  for (const auto& r : reads) {
    SCOPED_TRACE(r.dump());
    const int64_t t0 = r["t0_ns"].get<int64_t>(), t1 = r["t1_ns"].get<int64_t>();
    if (r["fc"].get<int>() == 3) {
      // The counter module on its own port is not affected by the ADC's disappearance.
      ASSERT_TRUE(r.contains("counters"));
      EXPECT_TRUE(current_between(s.counters, std::vector<uint64_t>(4, 0), t0, t1,
                                  to_u64(r["counters"]), res));
      ++counters_ok;
      continue;
    }
    if (t1 < gone.ns()) {
      EXPECT_TRUE(r.contains("regs"));
      ++adc_before;
    } else if (t0 > gone.ns() + res + 50'000'000 && t1 < back.ns()) {
      // The server thread is woken through its eventfd and closes the listener and every
      // connection at once; 50 ms allow for scheduling. Connections are refused meanwhile.
      EXPECT_TRUE(r.contains("error"));
      ++adc_refused;
    } else if (t0 > back.ns() + res + 50'000'000) {
      EXPECT_TRUE(r.contains("regs"));
      ++adc_after;
    }
  }
  // Minimums that hold on a loaded machine (about a third of the idle counts).
  EXPECT_GE(adc_before, 3);
  EXPECT_GE(adc_refused, 2);
  EXPECT_GE(adc_after, 2);
  EXPECT_GE(counters_ok, 10);
}

TEST(SimDevicesModbus, SharedServerCounterDisappearClosesOnlyItsRequests) {
  TempDir dir;
  DeviceSet dev(options(dir));
  std::string error;
  ASSERT_TRUE(dev.open(error)) << error;
  PythonClient py("modbus_poll.py", {std::to_string(dev.modbus_port()), "1.6"});
  json j;
  ASSERT_TRUE(py.next(j));
  const HostTime origin = host_now() + Duration::from_ms(100);
  Scripted s = script(origin, 1.4);
  const HostTime gone = origin + Duration::from_ms(400), back = origin + Duration::from_ms(1000);
  insert_fault(s.events, DeviceFault{gone, kDeviceOdometer, FaultKind::Disappear, 0});
  insert_fault(s.events, DeviceFault{back, kDeviceOdometer, FaultKind::Return, 0});
  PlayerThread player(s.events, dev);
  const auto reads = py.rest();
  EXPECT_EQ(py.wait(), 0);
  const int64_t res = resolution_ns(player.join());

  int adc_ok = 0, odo_before = 0, odo_closed = 0, odo_after = 0;
  for (const auto& r : reads) {
    SCOPED_TRACE(r.dump());
    const int64_t t0 = r["t0_ns"].get<int64_t>(), t1 = r["t1_ns"].get<int64_t>();
    if (r["fc"].get<int>() == 4) {
      // The ADC shares the server and stays: its requests are answered throughout.
      ASSERT_TRUE(r.contains("regs"));
      EXPECT_TRUE(current_between(s.adc, std::vector<uint64_t>(8, 32768), t0, t1,
                                  to_u64(r["regs"]), res));
      ++adc_ok;
    } else if (t1 < gone.ns()) {
      EXPECT_TRUE(r.contains("counters"));
      ++odo_before;
    } else if (t0 > gone.ns() + res && t1 < back.ns()) {
      // A request for the vanished module closes the connection: pymodbus reports an error.
      EXPECT_TRUE(r.contains("error"));
      ++odo_closed;
    } else if (t0 > back.ns() + res) {
      EXPECT_TRUE(r.contains("counters"));
      ++odo_after;
    }
  }
  // Minimums that hold on a loaded machine (about a third of the idle counts).
  EXPECT_GE(adc_ok, 10);
  EXPECT_GE(odo_before, 2);
  EXPECT_GE(odo_closed, 2);
  EXPECT_GE(odo_after, 2);
}

}  // namespace
}  // namespace trolley::sim::devices::test
