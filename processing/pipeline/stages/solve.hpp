#pragma once
// Stage "solving with wrong-fix rounds" of process_run: per pass, the GPS fixes reduced to the
// centre line (5.19)-(5.22), the observations of every epoch, the absolute model's smoother
// (5.41)-(5.78) over cfg.iterations linearisations, and in the last one the detection and
// exclusion of wrong RTK fixes (estimation/wrong_fix.hpp).
#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "processing/calibration/calibration.hpp"
#include "processing/estimation/absolute_model.hpp"
#include "processing/pipeline/config.hpp"
#include "processing/pipeline/stages/gps_fixes.hpp"
#include "processing/pipeline/stages/pass_preparation.hpp"

namespace trolley::pipeline {

struct PassSolution {
  std::vector<estimation::EpochObservations> obs;  ///< per slot, as the final smoothing saw them
  estimation::SmootherResult res;                  ///< the final smoothing
  std::vector<uint8_t> wrong_fix;                  ///< per GPS fix of the pass: 1 = suspected wrong fix, excluded
  Eigen::VectorXd gps_E, gps_N, gps_H;             ///< fixes reduced to the centre line, last iteration (NaN: unusable)
  Eigen::VectorXd raw_E, raw_N, raw_H;             ///< the same in the first iteration (independent of any filter result)
};

/// Solves one prepared pass; `keep_forward` keeps the last smoothing's forward filter. False
/// with `error` ("pass N: ...") when a smoothing fails.
bool solve_pass(const PreparedPass& P, const GpsFixes& gps, const calibration::Calibration& cal, const ProcessingConfig& cfg,
                bool keep_forward, PassSolution& out, std::string& error);

}  // namespace trolley::pipeline
