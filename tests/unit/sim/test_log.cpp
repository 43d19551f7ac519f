// `trolley-sim log`: the run reads back cleanly with the project's reader, has the daemon's
// source layout, per-source sequences, the ADAM register map, the fault records, and a
// calibration snapshot with exactly the keys of config/calibration.example.toml.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <set>
#include <toml++/toml.h>
#include <unistd.h>

#include "daq/log/reader.hpp"
#include "tools/trolley-sim/model/events.hpp"
#include "tools/trolley-sim/model/logsynth.hpp"
#include "tools/trolley-sim/model/trolley_params.hpp"

namespace trolley::sim {
namespace {

namespace fs = std::filesystem;

std::set<std::string> toml_keys(const toml::table& t, const std::string& prefix = "") {
  std::set<std::string> out;
  for (const auto& [k, v] : t) {
    const std::string key = prefix + std::string(k.str());
    if (const toml::table* sub = v.as_table()) {
      auto s = toml_keys(*sub, key + ".");
      out.insert(s.begin(), s.end());
    } else {
      out.insert(key);
    }
  }
  return out;
}

TEST(SimCalibration, HasExactlyTheKeysOfTheExampleCalibration) {
  std::string err;
  auto sc = load_scenario("config/scenarios/short-gps.toml", err);
  ASSERT_TRUE(sc) << err;
  const toml::table mine = toml::parse(calibration_toml(*sc, 1));
  const toml::table example = toml::parse_file("config/calibration.example.toml");
  EXPECT_EQ(toml_keys(mine), toml_keys(example));
  // What a good calibration finds: the true characteristic (no calibration error configured).
  const TrolleyParams tp = true_parameters(*sc);
  EXPECT_DOUBLE_EQ(mine["inclinometer"]["cross"]["gain_rad"].value_or(0.0), tp.incl_cross.gain);
  EXPECT_NEAR(mine["odometer"]["wheel_radius_left_m"].value_or(0.0), tp.wheel_radius_m[0], 1e-15);
}

TEST(SimLog, RunReadsBackWithDaemonLayoutAndFaults) {
  std::string err;
  auto sc = load_scenario("config/scenarios/short-gps.toml", err);
  ASSERT_TRUE(sc) << err;
  sc->motion.segments = {{MotionSegment::Stop, 5.0, 0, 0}, {MotionSegment::Walk, 0, 60.0, 1.5}};
  sc->faults.modbus_timeouts.push_back({kDeviceAdc, 10.0, 2.0, 0});
  sc->faults.disappear.push_back({kDeviceGps, 20.0, 5.0, 0});
  sc->faults.pps_dropouts.push_back({kDevicePps, 30.0, 3.0, 0});
  const fs::path dir = fs::temp_directory_path() / ("trolley-sim-log-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  LogStats st;
  ASSERT_TRUE(synthesize_log(*sc, 1, dir, st, err)) << err;

  log::RunReader r;
  ASSERT_TRUE(r.open(dir, err)) << err;
  ASSERT_TRUE(r.manifest_ok()) << r.manifest_error();
  const log::Manifest& m = r.manifest();
  ASSERT_EQ(m.sources.size(), 5u);
  EXPECT_EQ(m.sources[0].kind, "daemon");
  EXPECT_EQ(m.sources[kDeviceGps].kind, "nmea-gps");
  EXPECT_EQ(m.sources[kDeviceAdc].kind, "adc-modbus");
  EXPECT_EQ(m.sources[kDeviceOdometer].kind, "odometer-modbus");
  EXPECT_EQ(m.sources[kDevicePps].kind, "pps-socket");
  EXPECT_FALSE(m.interrupted);
  EXPECT_EQ(m.calibration_snapshot, calibration_toml(*sc, 1));
  // trolley-process's projection schema (docs/log-format.md), which it reads back.
  EXPECT_EQ(m.extras["projection"]["kind"], "transverse-mercator");
  EXPECT_FALSE(m.extras["projection"].contains("type"));
  EXPECT_EQ(m.extras["projection"]["lon0_deg"], sc->projection.lon0_deg);

  std::map<uint16_t, uint64_t> next_seq;
  std::map<std::pair<uint16_t, log::RecordType>, int> count;
  int adc_errors = 0, gps_disc = 0, gps_conn = 0;
  double last_pps_s = -1, max_pps_gap = 0;
  log::RecordView v;
  while (r.next(v)) {
    const auto& h = v.header;
    EXPECT_EQ(h.sequence, next_seq[h.source]++) << "source " << h.source;
    EXPECT_TRUE(h.flags & log::kFlagSimulated);
    EXPECT_EQ(h.gps_time_ns, kUnknownTimeNs);
    ++count[{h.source, h.type}];
    if (h.type == log::RecordType::AdcFrame) {
      log::AdcFrame f;
      ASSERT_TRUE(log::AdcFrame::decode(v.payload, f));
      ASSERT_EQ(f.raw.size(), 8u);
      for (size_t i = 0; i < 8; ++i) {
        ASSERT_GE(f.raw[i], 0);
        ASSERT_LE(f.raw[i], 65535);
        EXPECT_DOUBLE_EQ(f.volts[i], f.raw[i] * 10.0 / 65535.0 - 5.0);  // drivers/adc/README.md
      }
      EXPECT_NEAR(f.volts[6], 4.8, 0.001);  // reference channel
    }
    if (h.type == log::RecordType::DeviceStatus) {
      log::DeviceStatus s;
      ASSERT_TRUE(log::DeviceStatus::decode(v.payload, s));
      if (h.source == kDeviceAdc && s.state == log::DeviceState::Error) ++adc_errors;
      if (h.source == kDeviceGps && s.state == log::DeviceState::Disconnected) ++gps_disc;
      if (h.source == kDeviceGps && s.state == log::DeviceState::Connected) ++gps_conn;
    }
    if (h.type == log::RecordType::PpsEvent) {
      const double t = h.host_time.seconds();
      if (last_pps_s > 0) max_pps_gap = std::max(max_pps_gap, t - last_pps_s);
      last_pps_s = t;
    }
  }
  EXPECT_TRUE(r.stats().clean());
  // 2 s of ADC timeouts at 50 Hz: every lost poll is an Error status (the driver's behaviour).
  EXPECT_NEAR(adc_errors, 100, 2);
  EXPECT_EQ(gps_disc, 1);
  EXPECT_EQ(gps_conn, 2);  // at the start and on return
  EXPECT_NEAR(max_pps_gap, 4.0, 0.01);  // 3 s dropout: pulses at 30, 31, 32 missing
  EXPECT_GT((count[{kDeviceOdometer, log::RecordType::OdometerSample}]), 20 * 40);
  EXPECT_EQ((count[{0, log::RecordType::ConfigBlob}]), 2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace trolley::sim
