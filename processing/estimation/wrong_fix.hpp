#pragma once
// Detection of wrong RTK fixes: stretches of GPS epochs reported as fixed whose positions are
// offset by a few centimetres (a wrong integer ambiguity), found in the residuals of a smoothed
// solution.
//
// Why a separate test: a wrong fix of 3-5 cm against RTK sigmas of 8 mm (horizontal) / 20 mm
// (vertical) passes the filters' epoch-by-epoch Mahalanobis gate -- each single epoch is only 2-4
// sigma off, and after a few epochs the filter has followed the offset. Nor does the size of the
// residuals inside the stretch give it away: the smoothed plan is held by the wheels' curvature,
// but that curvature's bias wanders with wheel dirt (estimation::kCurvatureBias), so over 50-60 m
// the smoother can bend towards the stretch smoothly at little cost, and the residuals inside and
// next to it are 1-2 cm of opposite signs. What the wheels do not allow is a sharp bend: a wrong
// fix begins and ends with a STEP of the full offset from one epoch to the next, in plan and
// height at once, which no track shape and no slowly correlated receiver error makes.
//
// The test: at every epoch, the difference of the mean normalised residuals in the half_window_s
// after it and before it (a step estimate; across-track and height: along-track the smoothed
// chainage drifts wherever fixes are left out, see wrong_fix.cpp), scaled robustly (1.4826 x MAD
// of all step estimates of the pass, so the receiver's correlated error and the smoother's own
// behaviour set the scale, not the nominal sigma), against a chi-square threshold with 2 degrees
// of freedom; a step is the local maximum of that statistic within the half window. A wrong fix
// is a step followed by one of the opposite direction (the ambiguity set switches back): the
// epochs from the first to just before the second are suspect, widened by dilate_epochs. Windows
// do not reach across a gap of more than max_gap_s without valid fixes (an outage: the plan's
// drift over it is not a step); a step without a returning partner (a wrong fix at the start or
// end of a pass or of an outage) is not flagged, because either side could be the wrong one.
//
// The pipeline runs it after a detection smoothing, excludes the suspects, smooths again (the
// solution is then no longer pulled towards the offset and the steps sharpen), at most twice,
// then smooths at full weight without them.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace trolley::estimation {

/// One GPS epoch: observation minus smoothed solution, with the observation's sigmas.
struct GpsResidual {
  double t_s = 0;                    ///< time, s, any origin, non-decreasing
  double dE_m = 0, dN_m = 0, dH_m = 0;  ///< residual of the centre-line position, grid, m
  double sigma_h_m = 0, sigma_v_m = 0;  ///< the observation's sigma (horizontal per axis, vertical)
  bool valid = false;                ///< false: no usable observation at this epoch (ignored)
  double azimuth_rad = 0;            ///< smoothed azimuth of motion (north, clockwise): across = dE cos - dN sin
};

struct WrongFixParams {
  bool enabled = true;
  /// Length of each of the two windows (before, after) of the step estimate, s: 8 s = 8 epochs
  /// at 1 Hz. A 1.3 cm step at 8 mm noise then stands at chi2 ~ 40; shorter windows average less
  /// noise, longer ones merge the two ends of a short stretch (stretches shorter than about the
  /// window are found weakened or not at all; a few seconds of a wrong fix cost little).
  double half_window_s = 8.0;
  int min_epochs = 4;   ///< valid epochs needed in each window for a step estimate
  /// chi-square (2 dof) threshold on the robustly scaled step; 25 is p ~ 4e-6 per independent
  /// test, and a false stretch needs two false steps of opposite directions in a row.
  double chi2_threshold = 25.0;
  /// The two steps of a stretch must point in opposite directions: the cosine of the angle
  /// between the first and the negated second (scaled components) at least this.
  double min_opposition = 0.5;
  double max_duration_s = 900.0;  ///< longest stretch paired, s
  double max_gap_s = 5.0;         ///< windows do not reach across a longer time without valid fixes, s
  /// Each stretch is widened by this many valid epochs on both sides: a step is placed to about
  /// one epoch, and one good fix lost on each side costs little.
  int dilate_epochs = 1;
};

struct WrongFixResult {
  std::vector<uint8_t> suspect;  ///< per input epoch: 1 = suspected wrong fix
  std::size_t suspects = 0;      ///< number of suspect epochs
  std::size_t stretches = 0;     ///< number of runs of consecutive suspects
  std::size_t steps = 0;         ///< steps found (paired or not)
  double scale[2] = {0, 0};      ///< robust scale of the step estimates (across, height), in sigmas
};

/// Flags suspected wrong fixes in one pass's GPS residuals (see the file comment).
[[nodiscard]] WrongFixResult detect_wrong_fixes(std::span<const GpsResidual> residuals, const WrongFixParams& params);

}  // namespace trolley::estimation
