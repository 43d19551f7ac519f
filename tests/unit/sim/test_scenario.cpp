// Scenario parsing: the shipped scenarios load with the intended extent; errors name
// file:line:col and the full key.
#include <gtest/gtest.h>

#include "tools/trolley-sim/model/events.hpp"
#include "tools/trolley-sim/model/world.hpp"

namespace trolley::sim {
namespace {

double duration_of(const char* path, double& min_s, double& max_s) {
  std::string err;
  auto sc = load_scenario(path, err);
  EXPECT_TRUE(sc) << err;
  if (!sc) return 0;
  World w;
  EXPECT_TRUE(w.build(*sc, 1, err)) << err;
  min_s = w.motion().min_chainage();
  max_s = w.motion().max_chainage();
  return w.duration_s();
}

TEST(SimScenario, ShippedScenariosHaveTheirIntendedExtent) {
  double lo = 0, hi = 0;
  const double short_s = duration_of("config/scenarios/short-gps.toml", lo, hi);
  EXPECT_NEAR(short_s, 180.0, 15.0);  // "3 minutes"
  EXPECT_GT(hi - lo, 240.0);
  const double fb = duration_of("config/scenarios/fwd-bwd-gps.toml", lo, hi);
  EXPECT_GT(fb, 2 * short_s - 30);
  const double long_s = duration_of("config/scenarios/long-gps.toml", lo, hi);
  EXPECT_GT(long_s, 2.5 * 3600);      // "about 3 hours"
  EXPECT_GT(hi - lo, 9900.0);         // "10 km"
}

std::string parse_error(const std::string& text) {
  std::string err;
  auto sc = parse_scenario(text, "x.toml", err);
  EXPECT_FALSE(sc);
  return err;
}

const char* kMinimal =
    "[track]\nelements = [ { type = \"line\", length_m = 100.0 } ]\n"
    "[motion]\nsegments = [ { type = \"walk\", to_chainage_m = 50.0 } ]\n";

TEST(SimScenario, MinimalScenarioParses) {
  std::string err;
  EXPECT_TRUE(parse_scenario(kMinimal, "x.toml", err)) << err;
}

TEST(SimScenario, ErrorsCarryFileLineColumnAndKey) {
  EXPECT_EQ(parse_error(std::string(kMinimal) + "foo = 1\n"), "x.toml:5:1: motion.foo: unknown key");
  EXPECT_EQ(parse_error(std::string(kMinimal) + "[gps]\nrate_hz = \"fast\"\n"),
            "x.toml:6:11: gps.rate_hz: must be a number");
  EXPECT_EQ(parse_error(std::string(kMinimal) + "[gps]\nrate_hz = -1\n"), "x.toml:6:11: gps.rate_hz: must be > 0");
  const std::string e = parse_error("[track]\nelements = [ { type = \"spiral\", length_m = 1.0 } ]\n");
  EXPECT_EQ(e, "x.toml:1:1: motion: missing (required)\n"
               "x.toml:2:23: track.elements[0].type: unknown value \"spiral\" (expected one of: \"line\", \"arc\", \"clothoid\")");
  EXPECT_NE(parse_error("[motion]\nsegments = []\n").find("x.toml:1:1: track: missing (required)"), std::string::npos);
  EXPECT_NE(parse_error("[track\n").find("x.toml:1:"), std::string::npos);  // TOML syntax error
  EXPECT_NE(parse_error(std::string(kMinimal) + "[[faults.disappear]]\ndevice = \"camera\"\nt_s = 1\nduration_s = 1\n")
                .find("faults.disappear[0].device: unknown value \"camera\""),
            std::string::npos);
}

TEST(SimScenario, EveryErrorAtOnceInFileOrder) {
  // Not only the first: a wrong type, a range, an unknown key, an unknown item and a missing key
  // in one pass, sorted by position.
  const std::string text = std::string(kMinimal) +  // lines 1..4
                           "[gps]\n"                                  // 5
                           "rate_hz = \"fast\"\n"                   // 6
                           "sentences = [\"GGA\", \"XYZ\"]\n"     // 7
                           "[adc]\n"                                  // 8
                           "crosstalk = 2\n"                          // 9
                           "colour = 1\n"                             // 10
                           "[[odometer.slips]]\n"                     // 11
                           "fraction = 0.5\n";                        // 12
  EXPECT_EQ(parse_error(text),
            "x.toml:6:11: gps.rate_hz: must be a number\n"
            "x.toml:7:21: gps.sentences: unknown item \"XYZ\" (expected one of: \"GGA\", \"RMC\", \"ZDA\", \"GST\", \"PJK\")\n"
            "x.toml:9:13: adc.crosstalk: out of range (0..1)\n"
            "x.toml:10:1: adc.colour: unknown key\n"
            "x.toml:11:1: odometer.slips[0].t_s: missing (required)");
}

}  // namespace
}  // namespace trolley::sim
