#pragma once
// Stage "summary" of process_run: what summary.json says about the run — per pass (direction,
// synchronisation, GPS, bridged epochs, wrong fixes, the wheels' curvature bias), the forward
// filter's observation counts and innovations, residuals of the observations against the
// smoothed solution, blunders, geoid and time figures.
#include <array>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "processing/estimation/absolute_model.hpp"
#include "processing/pipeline/config.hpp"
#include "processing/pipeline/load.hpp"
#include "processing/pipeline/stages/gps_fixes.hpp"
#include "processing/pipeline/stages/pass_preparation.hpp"
#include "processing/pipeline/stages/reconstruction.hpp"
#include "processing/pipeline/stages/solve.hpp"
#include "processing/pipeline/stages/timed_inputs.hpp"

namespace trolley::pipeline {

/// Count, mean and RMS per named quantity; non-finite values are left out.
struct ResidualStats {
  std::map<std::string, std::array<double, 3>> acc;  ///< n, sum, sum of squares
  void add(const std::string& k, double v);
  nlohmann::json json() const;  ///< {name: {count, mean, rms}}
};

/// What the passes add up to over the run.
struct RunTotals {
  nlohmann::json passes = nlohmann::json::array();
  nlohmann::json wrong_fix_stretches = nlohmann::json::array();
  estimation::FilterStats forward_stats;
  size_t gps_used = 0, wrong_fix_epochs = 0, geoid_outside = 0;
  ResidualStats residuals;  ///< observation minus smoothed solution
};

/// Residuals of the observations the forward filter used against the final smoothed solution:
/// GPS split into along / across the smoothed azimuth (mm, RTK fixed only) and normalised by
/// their sigma; cant, gauge, gradient in mm / mrad.
void add_residuals(ResidualStats& r, const PreparedPass& P, const PassSolution& S, const GpsFixes& gps, double cant_base_mm);

/// Adds one solved pass to the totals (its summary entry, wrong-fix stretches, filter counts).
void add_pass(RunTotals& t, const PreparedPass& P, const PassSolution& S, const GpsFixes& gps, const ProcessingConfig& cfg);

/// Writes the run's figures into `summary` (keys of its own; other keys are kept).
void write_summary(nlohmann::json& summary, const RunTotals& t, const RawRun& run, const TimedInputs& in,
                   const Reconstruction& rec, const GpsFixes& gps, const models::GeoidAlongTrack& geoid_points,
                   const ProcessingConfig& cfg, size_t epochs_rows,
                   size_t track_rows);

}  // namespace trolley::pipeline
