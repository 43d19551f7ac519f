// Event generator: ordering, rates and the presence of every event kind on short-gps.
#include <gtest/gtest.h>

#include "tools/trolley-sim/model/events.hpp"

namespace trolley::sim {
namespace {

Scenario load(const char* path) {
  std::string err;
  auto sc = load_scenario(path, err);
  EXPECT_TRUE(sc.has_value()) << err;
  return sc.value_or(Scenario{});
}

TEST(SimEvents, ShortScenarioYieldsAllKindsInHostTimeOrder) {
  Scenario sc = load("config/scenarios/short-gps.toml");
  Simulation sim(sc, 1, HostTime::from_ns(1000000000000));
  Event ev;
  HostTime last = HostTime::from_ns(0);
  size_t n[5] = {};
  while (sim.next(ev)) {
    const HostTime t = event_time(ev);
    ASSERT_GE(t, last);
    last = t;
    ++n[ev.index()];
  }
  const double dur = (sim.host_end() - HostTime::from_ns(1000000000000)).seconds();
  EXPECT_GT(dur, 150.0);
  EXPECT_NEAR(static_cast<double>(n[0]), dur, 2.0);         // NMEA bursts at 1 Hz
  EXPECT_NEAR(static_cast<double>(n[1]), dur, 2.0);         // PPS at 1 Hz
  EXPECT_NEAR(static_cast<double>(n[2]), dur * 50.0, 3.0);  // ADC at 50 Hz
  EXPECT_NEAR(static_cast<double>(n[3]), dur * 20.0, 3.0);  // odometer at 20 Hz
}

}  // namespace
}  // namespace trolley::sim
