// Inclinometer model: the pendulum of (4.33) against the closed-form step response (4.34)-(4.35),
// the ramp delay T_R of the whole sensor (0.29..0.31 s, thesis 4.4.5), and the same delay seen
// end to end through the simulated ADC on a cant ramp.
#include <gtest/gtest.h>

#include <cmath>

#include "tools/trolley-sim/model/events.hpp"
#include "tools/trolley-sim/model/sensors.hpp"
#include "tools/trolley-sim/model/trolley_params.hpp"
#include "tools/trolley-sim/model/world.hpp"

namespace trolley::sim {
namespace {

TEST(SimInclinometer, PendulumStepMatchesClosedForm434) {
  const double f0 = 20.0, D = 0.7, w0 = 2 * M_PI * f0;
  InclinometerDynamics p;
  p.configure(f0, D, 2 * D / w0, 1e-4);  // T_R = 2D/w0: no output filter, the bare pendulum
  EXPECT_EQ(p.filter_tau(), 0.0);
  p.reset(0.0);
  const double wd = w0 * std::sqrt(1 - D * D), phi = std::atan(D / std::sqrt(1 - D * D));
  for (int k = 1; k <= 1000; ++k) {
    const double y = p.step(1.0);
    const double t = k * 1e-4;
    const double ref = 1.0 - w0 / wd * std::exp(-D * w0 * t) * std::cos(wd * t - phi);
    ASSERT_NEAR(y, ref, 1e-9) << "t=" << t;  // exact discretisation of a step input
  }
}

TEST(SimInclinometer, RampDelayIsTheResponseTime) {
  InclinometerDynamics p;
  p.configure(20.0, 0.7, 0.3, 1e-3);
  p.reset(0.0);
  const double rate = 0.005;  // rad/s
  double y = 0;
  for (int k = 1; k <= 5000; ++k) y = p.step(rate * (k - 0.5) * 1e-3);  // ZOH of the mid-step value
  const double lag = (rate * 5.0 - y) / rate;
  EXPECT_NEAR(lag, 0.3, 1e-4);
}

// A straight with a 150 mm cant ramp over 30 m, walked at constant speed: the cross-inclination
// channel, reconstructed with (4.1)-(4.2) and the true characteristic, lags the true roll by T_R.
TEST(SimInclinometer, CantRampThroughAdcShowsThreeTenthsSecondResponse) {
  const char* text = R"(
name = "cant-ramp"
[track]
elements = [ { type = "line", length_m = 200.0 } ]
cant = [ { chainage_m = 60.0, cant_mm = 0.0 }, { chainage_m = 90.0, cant_mm = 150.0 } ]
[motion]
step_amplitude_m_s = 0.0
segments = [ { type = "stop", duration_s = 2.0 }, { type = "walk", to_chainage_m = 150.0, speed_m_s = 1.5 } ]
[trolley]
skew_mm = 0.0
[inclinometer]
noise_rad = 0.0
delta_rad = 0.0
epsilon_rad = 1.5707963267948966
[adc]
rate_hz = 200.0
noise_v = 0.0
)";
  std::string err;
  auto sc = parse_scenario(text, "cant-ramp.toml", err);
  ASSERT_TRUE(sc) << err;
  Simulation sim(*sc, 1, kLogHostOrigin);
  World world;
  ASSERT_TRUE(world.build(*sc, 1, err));
  const TrolleyParams tp = true_parameters(*sc);
  double sum_lag = 0;
  int n = 0;
  Event ev;
  while (sim.next(ev)) {
    const auto* a = std::get_if<AdcOut>(&ev);
    if (!a) continue;
    // Register quantisation as a client would see it.
    double v[8];
    for (int i = 0; i < 8; ++i) v[i] = adc_volts(adc_counts(a->volts[static_cast<size_t>(i)]));
    const double ys = (v[0] - v[7]) / (v[6] - v[7]);
    const double beta = tp.incl_cross.gain * ys + tp.incl_cross.offset;
    const double t = (sim.gps_of_host(a->t_host) - sc->start_gps).seconds();
    const Kinematics k = world.kinematics(t);
    // Middle of the ramp only (away from the ramp ends, where the lag is not yet steady).
    if (k.chainage_m < 68.0 || k.chainage_m > 88.0) continue;
    const double roll = std::asin(k.cant_mm / 1500.0);
    // d(roll)/dt: cant rises 150 mm per 30 m at 1.5 m/s = 7.5 mm/s on the 1500 mm base.
    const double rate = 7.5 / 1500.0 / std::sqrt(1 - std::pow(k.cant_mm / 1500.0, 2));
    sum_lag += (roll - beta) / rate;
    ++n;
  }
  ASSERT_GT(n, 1000) << n;
  const double lag = sum_lag / n;
  EXPECT_GE(lag, 0.29);
  EXPECT_LE(lag, 0.31);
}

}  // namespace
}  // namespace trolley::sim
