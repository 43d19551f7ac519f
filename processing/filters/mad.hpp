#pragma once
// Blunder labelling with the MAD filter, thesis 5.3.1, equations (5.2)-(5.4).
//
// For sample i and the window of `window` samples around it,
//   mad_i = median{ |x_j - median{x_j}| }                                           (5.2)
//   d_i   = |x_i - median{x_j}|                                                     (5.4)
// and the sample is a blunder when d_i > k * mad_i; (5.3) then substitutes median{x_j}.
// Samples are LABELLED, never deleted: the result keeps the input length, says which samples are
// blunders, and offers the (5.3) substitute as a separate column.
//
// Edges: the window keeps its full width and is shifted inwards at both ends of the series, so
// the first and last window/2 samples are judged against the first / last full window (the
// thesis does not say; shifting keeps k * mad meaningful where a truncated window would not).
// Non-finite samples (NaN = missing) are labelled `missing`, excluded from every median, and do
// not count as blunders. A window with fewer than 3 finite samples labels nothing.
//
// Quantised signals: on a channel that sits on one ADC code, mad = 0 and (5.3) would label every
// one-LSB step as a blunder. `mad_floor` (same unit as x, default 0 = exactly the thesis) is a
// lower bound for mad_i, e.g. one quantisation step.
#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace trolley::filters {

/// Parameters of (5.2)-(5.4). Thesis values (Figure 5-5): 21 samples, k = 4.
struct MadParams {
  int window = 21;         ///< samples in the window, odd, >= 3 (an even value is rounded up)
  double k = 4.0;          ///< threshold factor of (5.3), > 0
  double mad_floor = 0.0;  ///< lower bound of mad_i, unit of x (0 = thesis)
};

/// Per-sample label.
enum class SampleLabel : uint8_t { Good = 0, Blunder = 1, Missing = 2 };

struct MadResult {
  std::vector<SampleLabel> label;   ///< one per input sample
  Eigen::VectorXd substituted;      ///< (5.3): x_i, or median{x_j} where labelled a blunder; NaN where missing
  Eigen::VectorXd median;           ///< median{x_j} of each sample's window (NaN where undefined)
  Eigen::VectorXd mad;              ///< mad_i of (5.2) (after mad_floor)
  std::size_t blunders = 0;         ///< count of SampleLabel::Blunder
  std::size_t missing = 0;          ///< count of SampleLabel::Missing
  [[nodiscard]] bool good(std::size_t i) const { return label[i] == SampleLabel::Good; }
};

/// Labels the blunders of one channel (e.g. gauge, cross or long inclination) with (5.2)-(5.4).
/// O(n * window) (a sorted window updated by one value in, one out per sample), no allocation
/// per sample. Invalid params (window < 3, k <= 0)
/// are clamped to window 3 and k = 4.
[[nodiscard]] MadResult mad_label(const Eigen::VectorXd& x, const MadParams& params = {});

}  // namespace trolley::filters
