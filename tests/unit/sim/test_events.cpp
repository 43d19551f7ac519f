// Event generator: ordering, rates and the presence of every event kind on short-gps.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "tools/trolley-sim/model/events.hpp"
#include "tools/trolley-sim/model/track.hpp"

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

namespace trolley::sim {
namespace {

// Odometer counts against the geometry computed here: 2000 ppr x 4 edges per revolution of a
// wheel of radius r (1 + radius error) rolling on its rail, the left rail longer than the axis
// by (g/2) * (heading change) through the right curve of short-gps. Forward then backward over
// the same stretch: the backward counts equal the forward counts.
TEST(SimOdometer, CountsMatchRailLengthsForwardAndBackward) {
  Scenario sc = load("config/scenarios/fwd-bwd-gps.toml");
  sc.odometer.dirt_noise = 0.0;
  Simulation sim(sc, 1, kLogHostOrigin);
  Event ev;
  std::array<log::WheelCounts, 2> at_turn{}, last{};
  while (sim.next(ev)) {
    if (auto* o = std::get_if<OdoOut>(&ev)) {
      if (o->counts[0].backward == 0) at_turn = o->counts;
      last = o->counts;
    }
  }
  // Heading change from chainage 5 to 250: clothoid 60 m to R 300 (0.1 rad), arc 100 m
  // (1/3 rad), 30 m into the 60 m clothoid back to the straight (0.075 rad) -- plus the slew's:
  // the wheels roll on the real rails, whose heading differs from the design's by the slew
  // rate (mm/m = mrad), taken from the track model at both ends.
  Track track;
  std::string err;
  ASSERT_TRUE(track.build(sc, 1, 0.0, 300.0, err)) << err;
  const double slew_turn = (track.at(250.0).azimuth_rad - track.design().point(250.0).azimuth_rad) -
                           (track.at(5.0).azimuth_rad - track.design().point(5.0).azimuth_rad);
  EXPECT_LT(std::fabs(slew_turn), 1e-3);  // a few 0.1 mrad: the slew is millimetres
  const double dtheta = 0.1 + 100.0 / 300.0 + (30.0 - 7.5) / 300.0 + slew_turn;
  const double half_g = 0.7175, L = 245.0;
  const double r = 0.0625;
  const double left = (L + half_g * dtheta) / (2 * M_PI * r * (1 + 2e-4)) * 8000;
  const double right = (L - half_g * dtheta) / (2 * M_PI * r * (1 - 1e-4)) * 8000;
  EXPECT_NEAR(static_cast<double>(at_turn[0].forward), left, 2.0);
  EXPECT_NEAR(static_cast<double>(at_turn[1].forward), right, 2.0);
  EXPECT_EQ(at_turn[0].backward, 0u);
  EXPECT_NEAR(static_cast<double>(last[0].backward), left, 2.0);
  EXPECT_NEAR(static_cast<double>(last[1].backward), right, 2.0);
  EXPECT_EQ(last[0].forward, at_turn[0].forward);
}

}  // namespace
}  // namespace trolley::sim
