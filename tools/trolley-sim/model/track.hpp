#pragma once
// The real track: the design alignment plus track errors, all functions of chainage (so a
// forward and a backward run over the same stretch see the same track).
//
// Errors per component (slew right +, lift up +, cant, gauge; mm): a sum of sinusoids plus a
// random walk band-limited to wavelengths between 3 m and 200 m (generated on a 0.25 m grid:
// white increments, smoothed twice with a 3 m moving window, minus its 200 m moving average),
// plus isolated features: weld seams (a short dip in lift, and a spike seen by the gauge levers)
// and twist faults (a triangular cant bump).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "processing/geometry/alignment.hpp"
#include "tools/trolley-sim/model/scenario.hpp"

namespace trolley::sim {

struct TrackPoint {
  double E_m = 0, N_m = 0, H_m = 0;   ///< real track axis
  double azimuth_rad = 0, curvature_per_m = 0;
  double gradient = 0;                ///< dH/ds of the real axis
  double cant_mm = 0;                 ///< real cant (left rail higher +)
  double twist_mm_per_m = 0;          ///< d(cant)/ds
  double gauge_mm = 0;
  double slew_mm = 0, lift_mm = 0;    ///< real minus design (slew positive to the right)
  double weld_spike_mm = 0;           ///< gauge-lever spike at a weld seam (sensor effect)
};

class Track {
 public:
  /// Builds the alignment and the error profiles over [min_s, max_s] (with margins).
  bool build(const Scenario& sc, uint64_t seed, double min_s, double max_s, std::string& error);
  const geometry::Alignment& design() const { return *design_; }
  /// Full point (includes the horizontal position: the expensive part).
  TrackPoint at(double s) const;
  /// Cheap subset for sensor dynamics: cant, twist, gradient, curvature, gauge (no E/N/H).
  TrackPoint attitude_at(double s) const;

 private:
  struct Profile {
    std::vector<double> v;  ///< mm on the grid
    double value(double s, double s0, double ds) const;
    double slope(double s, double s0, double ds) const;  ///< mm per m
  };
  double error_mm(const ErrorComponent& c, const Profile& p, double s) const;
  double error_rate(const ErrorComponent& c, const Profile& p, double s) const;
  std::optional<geometry::Alignment> design_;
  TrackErrors err_;
  Profile slew_, lift_, cant_, gauge_;
  double grid_s0_ = 0, grid_ds_ = 0.25;
};

}  // namespace trolley::sim
