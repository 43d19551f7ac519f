#pragma once
// The simulated trolley's real sensor parameters, and the calibration a good calibration
// procedure would find for it (config/calibration.example.toml schema, owned by processing).
#include <array>
#include <cstdint>
#include <string>

#include "tools/trolley-sim/model/scenario.hpp"

namespace trolley::sim {

/// Linear characteristic y = gain * y_s + offset of a ratiometric channel (4.1)-(4.2).
struct ChannelParams {
  int channel = 0;
  double gain = 1, offset = 0;
};

struct TrolleyParams {
  ChannelParams incl_cross, incl_long, lever_left, lever_right, pt100_box, pt100_ambient;
  int reference_channel = 6, ground_channel = 7;
  double delta_rad = 0, epsilon_rad = 1.5707963267948966, response_time_s = 0.3;
  double lever_length_m = 0.15, gauge_base_m = 1.4;
  std::array<double, 2> wheel_radius_m{0.0625, 0.0625};  ///< effective (with radius error)
};

/// The real trolley: nominal characteristics (those of config/calibration.example.toml) with
/// the scenario's sensor errors (inclinometer gain/zero errors, wheel radius errors).
TrolleyParams true_parameters(const Scenario& sc);

/// The calibration as `calibration.toml` text: the true parameters perturbed by the
/// scenario's [calibration_error] (seeded draws: gain_rel relative, offset_rad absolute,
/// radius_rel relative, each a 1-sigma value).
std::string calibration_toml(const Scenario& sc, uint64_t seed);

}  // namespace trolley::sim
