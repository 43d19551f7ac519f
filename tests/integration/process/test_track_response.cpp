// Short wavelengths through the whole chain (issue 13): a 5 m wave of cant and gauge simulated,
// processed with the defaults and projected onto the wave like the simulator's truth
// (processing/products/wave_fit.hpp). The smoother once kept 17 % of it. The bench
// tools/bench/track_response measures the whole transfer function; this test only guards the
// 5 m point at one speed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include "processing/products/table.hpp"
#include "processing/products/wave_fit.hpp"
#include "tests/integration/process/harness.hpp"

namespace fs = std::filesystem;
using namespace trolley;
using test::sh;

namespace {

constexpr double kWavelength_m = 5.0;

struct Response {
  double ratio = NAN, lag_mm = NAN;
};

// The wave in `column` of track.csv against the truth at the same chainage, between chainage
// 20 and 80 m (the walk at 1.2 m/s from 5 to 95 m cruises from 8.6 m to 91.4 m).
Response response(const products::Table& track, const products::Table& truth, const char* column) {
  std::vector<double> tl, ty;
  for (size_t i = 0; i < truth.rows(); ++i)
    if (truth.col("speed_m_s")[i] > 0.01 && (tl.empty() || truth.col("chainage_m")[i] > tl.back()))
      tl.push_back(truth.col("chainage_m")[i]), ty.push_back(truth.col(column)[i]);
  std::vector<double> l, yp, yt;
  for (size_t i = 0; i < track.rows(); ++i) {
    const double c = track.col("chainage_m")[i];
    if (c < 20.0 || c > 80.0) continue;
    const size_t b = static_cast<size_t>(std::upper_bound(tl.begin(), tl.end(), c) - tl.begin());
    if (b == 0 || b >= tl.size()) continue;
    const double w = (c - tl[b - 1]) / (tl[b] - tl[b - 1]);
    l.push_back(c), yp.push_back(track.col(column)[i]), yt.push_back(ty[b - 1] + w * (ty[b] - ty[b - 1]));
  }
  const auto fp = products::fit_wave(l, yp, kWavelength_m), ft = products::fit_wave(l, yt, kWavelength_m);
  if (!fp.samples || !ft.samples) return {};
  return {fp.amplitude / ft.amplitude, 1e3 * products::chainage_lag_m(fp, ft, kWavelength_m)};
}

}  // namespace

TEST(TrackResponse, FiveMetreCantAndGaugeWavesKeepTheirAmplitude) {
  const fs::path dir = fs::temp_directory_path() / ("trolley-track-response-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string sc = "tests/integration/process/cant-wave-5m.toml";
  ASSERT_EQ(sh(test::sim() + " log " + sc + " -o " + (dir / "run").string()).code, 0);
  ASSERT_EQ(sh(test::sim() + " truth " + sc + " -o " + (dir / "truth.csv").string()).code, 0);
  const auto p = sh(test::proc() + " run " + (dir / "run").string() + " -o " + (dir / "out").string() + " --quiet");
  ASSERT_EQ(p.code, 0) << p.out;
  std::string err;
  const auto track = products::read_csv((dir / "out" / "track.csv").string(), err);
  const auto truth = products::read_csv((dir / "truth.csv").string(), err);
  ASSERT_TRUE(track && truth) << err;
  const Response cant = response(*track, *truth, "cant_mm");
  const Response gauge = response(*track, *truth, "gauge_mm");
  // 0.9: the guard the issue asks for (the target of the bench is 0.95-1.05); above 1.1 the
  // processing would invent amplitude. 20 mm: the lag target.
  EXPECT_GE(cant.ratio, 0.9);
  EXPECT_LE(cant.ratio, 1.1);
  EXPECT_LE(std::abs(cant.lag_mm), 20.0);
  EXPECT_GE(gauge.ratio, 0.9);
  EXPECT_LE(gauge.ratio, 1.1);
  EXPECT_LE(std::abs(gauge.lag_mm), 20.0);
  RecordProperty("cant_ratio", std::to_string(cant.ratio));
  fs::remove_all(dir);
}
