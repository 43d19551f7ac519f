#include <gtest/gtest.h>

#include "processing/calibration/calibration.hpp"

using namespace trolley::calibration;

TEST(Calibration, ExampleFileParsesToTheDocumentedDefaults) {
  const auto r = load("config/calibration.example.toml");
  ASSERT_TRUE(r.ok) << r.error;
  const Calibration def;
  EXPECT_EQ(r.calibration.reference_channel, def.reference_channel);
  EXPECT_DOUBLE_EQ(r.calibration.cross.curve.gain, def.cross.curve.gain);
  EXPECT_DOUBLE_EQ(r.calibration.gauge_base_m, def.gauge_base_m);
  EXPECT_DOUBLE_EQ(r.calibration.antenna_body_m[2], def.antenna_body_m[2]);
  EXPECT_EQ(r.calibration.counts_per_rev, 8000);
}

TEST(Calibration, RoundTripsThroughToToml) {
  Calibration c;
  c.trolley = "T\"1";
  c.cross.curve.gain = 0.123456789012345;
  c.lever_right.lever_length_m = 0.1512;
  c.antenna_body_m = {0.01, -0.02, 1.234};
  const auto r = parse(to_toml(c), "roundtrip");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.calibration.trolley, c.trolley);
  EXPECT_DOUBLE_EQ(r.calibration.cross.curve.gain, c.cross.curve.gain);
  EXPECT_DOUBLE_EQ(r.calibration.lever_right.lever_length_m, 0.1512);
  EXPECT_DOUBLE_EQ(r.calibration.antenna_body_m[1], -0.02);
}

TEST(Calibration, ErrorsNameFileLineAndKey) {
  auto r = parse("[gauge]\nbase_m = 1.4\nbass_m = 2\n", "cal.toml");
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.error, "cal.toml:3:1: gauge.bass_m: unknown key");
  r = parse("[odometer]\n\ncounts_per_rev = \"8000\"\n", "cal.toml");
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.error, "cal.toml:3:18: odometer.counts_per_rev: must be an integer");
  r = parse("[gauge]\nbase_m = 7.0\n", "c");
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.error, "c:2:10: gauge.base_m: out of range (0.5..2)");
  r = parse("[boresight]\nantenna_body_m = [0, 1]\n", "c");
  EXPECT_FALSE(r.ok);
  r = parse("[nonsense]\nx = 1\n", "c");
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.error, "c:1:2: nonsense: unknown key");  // the unknown table itself
  // Every error at once, in file order.
  r = parse("[adc]\nreference_channel = 2\nground_channel = 2\n[gauge]\nbase_m = \"wide\"\n[boresight]\n"
            "prism_body_m = [0, 0, 11]\n",
            "c");
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.error,
            "c:3:18: adc.ground_channel: equals reference_channel\n"
            "c:5:10: gauge.base_m: must be a number\n"
            "c:7:23: boresight.prism_body_m: item out of range (-10..10)");
  r = parse("[gauge\n", "c");
  ASSERT_FALSE(r.ok);
  EXPECT_NE(r.error.find("c:1:"), std::string::npos);
}
