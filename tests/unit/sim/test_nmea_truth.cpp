// Emitted NMEA: framed and checked by the project's NMEA codec (drivers/nmea, written by another
// engineer), every sentence with a valid checksum, and the reported positions match the truth
// within the configured noise statistics (mean, sigma and the correlation that makes the errors
// "not white"), over thousands of epochs.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "drivers/nmea/framer.hpp"
#include "drivers/nmea/sentences.hpp"
#include "tools/trolley-sim/model/events.hpp"
#include "tools/trolley-sim/model/world.hpp"

namespace trolley::sim {
namespace {

// A parked-then-walking trolley on a straight and an arc; slow ADC/odometer so the test is
// dominated by GPS epochs. Correlation time 10 s so 4000 epochs hold ~200 independent samples.
const char* kScenario = R"(
name = "gps-stats"
start_utc = 2026-06-01T08:00:00Z
[track]
start_E_m = 600000.0
start_N_m = 200000.0
start_azimuth_rad = 1.2
start_H_m = 500.0
elements = [ { type = "line", length_m = 2000.0 }, { type = "arc", length_m = 3000.0, radius_m = 1500.0 } ]
[motion]
segments = [ { type = "stop", duration_s = 500.0 }, { type = "walk", to_chainage_m = 4500.0, speed_m_s = 1.2 } ]
[adc]
rate_hz = 1.0
[odometer]
rate_hz = 1.0
[gps]
white_h_m = 0.006
gm_h_m = 0.003
white_v_m = 0.015
gm_v_m = 0.008
correlation_time_s = 10.0
)";

struct Stats {
  double n = 0, sum = 0, sum2 = 0;
  void add(double x) { n += 1; sum += x; sum2 += x * x; }
  double mean() const { return sum / n; }
  double sigma() const { return std::sqrt(sum2 / n - mean() * mean()); }
};

TEST(SimNmea, ChecksumsValidAndPositionsMatchTruthStatistics) {
  std::string err;
  auto sc = parse_scenario(kScenario, "gps-stats.toml", err);
  ASSERT_TRUE(sc) << err;
  const uint64_t seed = 7;
  Simulation sim(*sc, seed, kLogHostOrigin);
  World world;
  ASSERT_TRUE(world.build(*sc, seed, err)) << err;

  nmea::Framer framer;
  std::map<std::string, int> types;
  std::vector<std::array<double, 3>> errs;  // E, N, H error per epoch (PJK)
  double max_gga_vs_pjk = 0;
  double gga_lat = 0, gga_lon = 0, gga_alt = 0;
  bool have_gga = false;
  Event ev;
  while (sim.next(ev)) {
    const auto* n = std::get_if<NmeaOut>(&ev);
    if (!n) continue;
    for (char c : n->bytes) {
      if (!framer.push(c)) continue;
      const nmea::Frame& f = framer.frame();
      ASSERT_EQ(f.status, nmea::FrameStatus::Ok) << f.text;
      const nmea::Decoded d = nmea::decode(f.text);
      ASSERT_TRUE(d.ok()) << f.text << " " << d.reason;
      ++types[std::string(d.type)];
      if (const auto* g = std::get_if<nmea::Gga>(&d.message)) {
        ASSERT_TRUE(g->fix_valid());
        EXPECT_EQ(*g->quality, 4);
        gga_lat = *g->lat_deg;
        gga_lon = *g->lon_deg;
        gga_alt = *g->alt_msl_m;
        have_gga = true;
      }
      if (const auto* p = std::get_if<nmea::Pjk>(&d.message)) {
        ASSERT_TRUE(p->fix_valid() && p->time && p->height_m);
        const double t_s = static_cast<double>(p->time->ns_of_day()) * 1e-9 - 8 * 3600.0;
        const Truth tr = world.truth(t_s);
        const double h = *p->height_m - sc->gps.geoid_separation_m;  // EHT -> orthometric
        errs.push_back({*p->grid_east_m - tr.antenna_m[0], *p->grid_north_m - tr.antenna_m[1],
                        h - tr.antenna_m[2]});
        ASSERT_TRUE(have_gga);
        double E = 0, N = 0;
        world.geo_to_grid(gga_lat, gga_lon, E, N);
        max_gga_vs_pjk = std::max({max_gga_vs_pjk, std::fabs(E - *p->grid_east_m),
                                   std::fabs(N - *p->grid_north_m), std::fabs(gga_alt - h)});
      }
    }
  }
  EXPECT_EQ(framer.counters().errors(), 0u);
  EXPECT_EQ(framer.counters().garbage_bytes, 0u);
  ASSERT_GT(errs.size(), 4000u);
  for (const char* t : {"GGA", "RMC", "ZDA", "GST", "PJK"})
    EXPECT_EQ(types[t], static_cast<int>(errs.size())) << t;
  // GGA lat/lon (1e-7 arc-minute = 0.19 mm) and PJK (0.1 mm) describe the same point.
  EXPECT_LT(max_gga_vs_pjk, 0.5e-3);

  Stats s[3];
  for (size_t k = 0; k < errs.size(); ++k)
    for (size_t i = 0; i < 3; ++i) s[i].add(errs[k][i]);
  const double sh = std::hypot(0.006, 0.003), sv = std::hypot(0.015, 0.008);
  // Mean: standard error ~ sqrt(white^2/n + gm^2 * 2 tau / T) = 0.2 mm (h), 0.55 mm (v);
  // bounds at ~5 standard errors.
  EXPECT_NEAR(s[0].mean(), 0.0, 1.0e-3);
  EXPECT_NEAR(s[1].mean(), 0.0, 1.0e-3);
  EXPECT_NEAR(s[2].mean(), 0.0, 2.5e-3);
  // Sigma: ~200 effective samples of the correlated part -> a few % scatter; allow 12 %.
  EXPECT_NEAR(s[0].sigma(), sh, 0.12 * sh);
  EXPECT_NEAR(s[1].sigma(), sh, 0.12 * sh);
  EXPECT_NEAR(s[2].sigma(), sv, 0.12 * sv);
  // Not white: lag-1 s autocorrelation = gm^2 exp(-1/10) / (white^2 + gm^2) = 0.181 (h).
  double c = 0, v = 0;
  for (size_t k = 1; k < errs.size(); ++k) {
    c += (errs[k][0] - s[0].mean()) * (errs[k - 1][0] - s[0].mean());
    v += (errs[k][0] - s[0].mean()) * (errs[k][0] - s[0].mean());
  }
  EXPECT_NEAR(c / v, 0.181, 0.06);
}

TEST(SimNmea, InjectedFaultsAreSeenByTheFramer) {
  std::string err;
  std::string text = kScenario;
  text += "[faults]\nnmea_garbage_per_s = 0.2\nnmea_bad_checksum = 0.05\nnmea_truncated = 0.03\n";
  auto sc = parse_scenario(text, "gps-faults.toml", err);
  ASSERT_TRUE(sc) << err;
  sc->motion.segments[0].duration_s = 100.0;
  sc->motion.segments[1].to_chainage_m = 300.0;
  Simulation sim(*sc, 3, kLogHostOrigin);
  nmea::Framer framer;
  Event ev;
  uint64_t sentences = 0;
  while (sim.next(ev))
    if (const auto* n = std::get_if<NmeaOut>(&ev))
      for (char c : n->bytes) sentences += framer.push(c) ? 1 : 0;
  const auto& k = framer.counters();
  ASSERT_GT(sentences, 1000u);
  // Expected fractions of the ~5 sentences per epoch: 5 % bad checksums, 3 % truncated
  // (a truncated sentence runs into the next one: the framer reports Truncated). Garbage
  // bursts precede the first sentence of an epoch and mostly count as garbage bytes.
  const double n = static_cast<double>(k.frames);
  EXPECT_NEAR(static_cast<double>(k.bad_checksum) / n, 0.05, 0.02);
  EXPECT_NEAR(static_cast<double>(k.truncated + k.bad_character + k.too_long) / n, 0.03, 0.015);
  EXPECT_GT(k.garbage_bytes, 0u);
}

}  // namespace
}  // namespace trolley::sim
