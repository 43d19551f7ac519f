#pragma once
// Stage "timed inputs" of process_run: the loaded run's ADC frames and odometer samples that the
// time map places on the GPS time scale, as seconds since a whole GPS second t0.
#include <Eigen/Core>

#include <string>
#include <vector>

#include "processing/calibration/calibration.hpp"
#include "processing/pipeline/load.hpp"
#include "processing/pipeline/retime.hpp"
#include "timing/time.hpp"

namespace trolley::pipeline {

struct TimedInputs {
  GpsTime t0;                    ///< the whole GPS second at or before the first timed ADC frame
  std::vector<size_t> adc_rows;  ///< rows of run.adc inside the timed span, in order
  Eigen::VectorXd u_adc;         ///< s since t0, one per adc_rows
  std::vector<size_t> odo_rows;  ///< rows of run.odometer inside the timed span
  Eigen::VectorXd u_odo;         ///< s since t0, one per odo_rows
  Duration worst_sigma;          ///< largest 1-sigma time uncertainty of a timed ADC frame
};

/// The run has ADC frames with every channel the calibration names and odometer samples; false
/// with `error` naming what is missing.
bool check_inputs(const RawRun& run, const calibration::Calibration& cal, std::string& error);

/// Re-times ADC frames and odometer samples. False with `error` when fewer than 10 ADC frames or
/// 4 odometer samples lie inside the timed span. Needs check_inputs to have passed.
bool time_inputs(const RawRun& run, const TimeMap& time, TimedInputs& out, std::string& error);

}  // namespace trolley::pipeline
