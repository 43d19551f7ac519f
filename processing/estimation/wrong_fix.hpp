#pragma once
// Detection of wrong RTK fixes: stretches of GPS epochs reported as fixed whose positions are
// offset by a few centimetres (a wrong integer ambiguity), found in the residuals of a smoothed
// solution.
//
// Why a separate test: a wrong fix of 3-5 cm against RTK sigmas of 8 mm (horizontal) / 20 mm
// (vertical) passes the filters' epoch-by-epoch Mahalanobis gate -- each single epoch is only 2-4
// sigma off, and after a few epochs the filter has followed the offset. What gives it away is
// persistence: the smoothed trajectory is held by the odometer, the inclinations and the fixes on
// both sides, so residuals inside the stretch share one sign and size for tens of seconds, while
// good fixes scatter about zero. The test is on the mean of the normalised residuals over a
// sliding time window, scaled robustly (1.4826 x MAD of all window means of the pass, so the
// receiver's slowly correlated error sets the scale, not the nominal sigma), against a chi-square
// threshold with 3 degrees of freedom. An epoch is suspect when its centred window exceeds the
// threshold AND its own residual points the same way (its projection on the window mean is more
// than half the mean's length): good fixes next to a stretch, whose windows overlap it, stay in.
// Suspects close together are then joined into one stretch and each stretch widened by one epoch
// (fill_gap_epochs, dilate_epochs).
//
// The pipeline runs it after each smoothing, excludes the suspects, smooths again (the solution is
// then no longer pulled towards the offset, so the residuals inside the stretch grow to the full
// offset and its ends are found), at most twice, then smooths at full weight without them.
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
};

struct WrongFixParams {
  bool enabled = true;
  /// Half length of the window, s: 5 s = 11 epochs at 1 Hz. Shorter windows average less noise
  /// (a 3 cm offset at 8 mm needs about 5 epochs to stand out at the threshold); longer ones
  /// blur the ends of a stretch and start to see the receiver's 60 s correlated error.
  double half_window_s = 5.0;
  int min_epochs = 5;   ///< windows with fewer valid epochs are not tested
  /// Half length, s, of a running median subtracted from each residual component first: slow
  /// residual drifts (a wheel-curvature bias bending the plan over a hundred metres, the
  /// receiver's 60 s correlated error) are not wrong fixes; a wrong fix of up to this long stays
  /// a minority in the median's window and keeps its full size. 0 = no detrending.
  double detrend_half_window_s = 60.0;
  /// chi-square (3 dof) threshold on the robustly scaled window mean; 25 is p ~ 1.6e-5 for
  /// independent windows (overlapping windows of a 3 h run give some thousand independent tests:
  /// about 0.05 false stretches per run).
  double chi2_threshold = 25.0;
  /// Suspects separated by at most this many valid epochs are joined into one stretch: a wrong
  /// fix is one ambiguity set, and the epochs inside it whose noise happened to point back stay
  /// as wrong as their neighbours.
  int fill_gap_epochs = 3;
  /// Each stretch is widened by this many valid epochs on both sides: the test's window blurs
  /// the ends, and the first and last wrong fixes are the ones it misses (one good fix lost
  /// on each side costs little).
  int dilate_epochs = 1;
};

struct WrongFixResult {
  std::vector<uint8_t> suspect;  ///< per input epoch: 1 = suspected wrong fix
  std::size_t suspects = 0;      ///< number of suspect epochs
  std::size_t stretches = 0;     ///< number of runs of consecutive suspects
  double scale[3] = {0, 0, 0};   ///< robust scale of the window means (E, N, H), in sigmas
};

/// Flags suspected wrong fixes in one pass's GPS residuals (see the file comment).
[[nodiscard]] WrongFixResult detect_wrong_fixes(std::span<const GpsResidual> residuals, const WrongFixParams& params);

}  // namespace trolley::estimation
