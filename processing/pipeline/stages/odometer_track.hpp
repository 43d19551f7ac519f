#pragma once
// Stage "odometer path and passes" of process_run: the centre path (4.55) from both wheels, its
// split into passes at reversals (5.3.2) and its time derivatives at the odometer samples.
#include <Eigen/Core>

#include <string>
#include <vector>

#include "processing/calibration/calibration.hpp"
#include "processing/models/odometer.hpp"
#include "processing/pipeline/config.hpp"
#include "processing/pipeline/load.hpp"

namespace trolley::pipeline {

struct OdometerTrack {
  models::OdometerPath path;          ///< per timed odometer row (m)
  std::vector<models::Pass> passes;   ///< indices into the timed odometer rows
  Eigen::VectorXd speed_m_s;          ///< d path / dt (signed, chainage direction)
  Eigen::VectorXd accel_m_s2;         ///< d2 path / dt2
};

/// From the timed odometer `rows` at `u_odo` (s). False with `error` when the trolley never
/// moved passes.min_pass_m (no pass).
bool odometer_track(const OdometerColumns& odo, const std::vector<size_t>& rows, const Eigen::VectorXd& u_odo,
                    const calibration::Calibration& cal, const ProcessingConfig& cfg, OdometerTrack& out, std::string& error);

}  // namespace trolley::pipeline
