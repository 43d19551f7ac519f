#pragma once
// Stage "epoch products" of process_run: one typed row per filter epoch of a pass from an
// estimate (smoothed or forward), converted from the direction of motion back to the track's
// chainage direction (process.hpp), with the twist over the chainage; and the raw measurement
// tables. Rows are appended to products::Table columns (epochs.csv) in EpochRow's field order.
#include <string>
#include <vector>

#include "processing/calibration/calibration.hpp"
#include "processing/estimation/absolute_model.hpp"
#include "processing/pipeline/config.hpp"
#include "processing/pipeline/stages/gps_fixes.hpp"
#include "processing/pipeline/stages/pass_preparation.hpp"
#include "processing/pipeline/stages/reconstruction.hpp"
#include "processing/pipeline/stages/solve.hpp"
#include "processing/products/table.hpp"

namespace trolley::pipeline {

/// One row of epochs.csv. Sigmas are 1-sigma of the estimate; NaN where none exists.
struct EpochRow {
  double t_gps_s, chainage_m, E_m, N_m, H_m, azimuth_rad, curvature_per_m, cant_mm, twist_mm_per_m, gauge_mm,
      gradient_mrad, speed_m_s, odometer_scale, gradient_offset_mrad;
  double sigma_chainage_m, sigma_E_m, sigma_N_m, sigma_H_m, sigma_azimuth_rad, sigma_curvature_per_m, sigma_cant_mm,
      sigma_gauge_mm, sigma_gradient_mrad, sigma_speed_m_s, sigma_odometer_scale, sigma_gradient_offset_mrad;
  double sigma_twist_mm_per_m;
  double pass;       ///< pass number
  double gps_gap_s;  ///< time to the nearest accepted GPS fix (1e9: none)
  double bridged;    ///< 1 when gps_gap_s > products.bridged_gap_s
};

/// A column of epochs.csv: its name and field.
struct EpochField {
  const char* name;
  double EpochRow::*field;
};

/// Every column of epochs.csv in file order.
const std::vector<EpochField>& epoch_fields();

/// Adds the epochs.csv columns to an empty table.
void add_epoch_columns(products::Table& t);

/// The row of slot `s` of a solved pass from `est` (twist fields NaN; add_twist fills them).
EpochRow epoch_row(const PreparedPass& P, const PassSolution& S, const estimation::Estimates& est, size_t s,
                   double cant_base_mm, const ProcessingConfig& cfg);

/// Appends the rows of every slot of the pass from `est` to `t`, then its twist.
void append_pass_rows(products::Table& t, const PreparedPass& P, const PassSolution& S, const estimation::Estimates& est,
                      double cant_base_mm, const ProcessingConfig& cfg);

/// Twist over the base b, centred: (cant(l + b/2) - cant(l - b/2)) / b, on the pass's own
/// chainage axis, for the rows [first_row, t.rows()) of `t`.
void add_twist(products::Table& t, size_t first_row, double twist_base_m);

/// Adds the raw_adc (t_gps_s, pass, cant_mm, gauge_mm, gradient_mrad) and raw_gps (t_gps_s,
/// pass, E_m, N_m, H_m, quality) columns to empty tables.
void add_raw_columns(products::Table& raw_adc, products::Table& raw_gps);

/// Appends the pass's raw measurements: ADC at its samples, GPS reduced in the first iteration.
void append_raw_rows(products::Table& raw_adc, products::Table& raw_gps, const PreparedPass& P, const PassSolution& S,
                     const Reconstruction& rec, const GpsFixes& gps, double cant_base_mm);

}  // namespace trolley::pipeline
