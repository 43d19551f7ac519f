// Register images against the maps written down in drivers/adc/README.md and
// drivers/odometer/README.md (expected values worked out by hand from those documents).
#include <gtest/gtest.h>

#include "tools/trolley-sim/devices/registers.hpp"
#include "tools/trolley-sim/model/events.hpp"

namespace trolley::sim::devices {
namespace {

TEST(SimDevicesRegisters, CountersLowWordFirstPerReadme) {
  std::array<log::WheelCounts, 2> w{};
  w[0] = {0x12345678u, 0x0000ABCDu};   // left forward, left backward
  w[1] = {0x00010000u, 0xFFFFFFFFu};   // right forward, right backward
  const auto r = counter_registers(w);
  const std::array<uint16_t, 8> expected{0x5678, 0x1234, 0xABCD, 0x0000,
                                         0x0000, 0x0001, 0xFFFF, 0xFFFF};
  EXPECT_EQ(r, expected);
}

TEST(SimDevicesRegisters, CountersWrapAt2To32) {
  std::array<log::WheelCounts, 2> w{};
  w[0].forward = (uint64_t{1} << 32) + 5;      // 4294967301 -> 5
  w[1].backward = (uint64_t{3} << 32) + 65536;  // -> 65536 = (0, 1)
  const auto r = counter_registers(w);
  EXPECT_EQ(r[0], 5);
  EXPECT_EQ(r[1], 0);
  EXPECT_EQ(r[6], 0);
  EXPECT_EQ(r[7], 1);
}

// The ADC count the server publishes is the model's adc_counts(); check it against the README:
// 0x0000 = -5 V, 0xFFFF = +5 V, counts = round((V + 5) * 65535 / 10), saturating.
TEST(SimDevicesRegisters, AdcCountsPerReadme) {
  EXPECT_EQ(adc_counts(-5.0), 0);
  EXPECT_EQ(adc_counts(5.0), 65535);
  EXPECT_EQ(adc_counts(0.0), 32768);        // 32767.5 rounds up
  EXPECT_EQ(adc_counts(4.8), 64224);        // 9.8 * 6553.5 = 64224.3
  EXPECT_EQ(adc_counts(-7.0), 0);
  EXPECT_EQ(adc_counts(12.0), 65535);
  EXPECT_NEAR(adc_volts(64224), 4.8, 10.0 / 65535);  // one count
}

}  // namespace
}  // namespace trolley::sim::devices
