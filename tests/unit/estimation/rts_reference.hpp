#pragma once
// The Rauch-Tung-Striebel smoother on the absolute model, as a test reference for the product's
// two-filter smoother (estimation::smooth): both agree to rounding for a linear model (a pass
// linearised about a reference). It runs the library's own forward loop (detail::run_forward),
// keeping every prediction, a-posteriori estimate and Phi, and the backward filter for the counts.
#include <span>

#include "processing/estimation/absolute_model.hpp"

namespace trolley::test {

/// Forward filter, backward filter (counts and gaps only) and RTS smoother; the same options as
/// smooth (keep_forward, keep_backward, smoothed_sigma, store_covariance, reference, initial_*).
estimation::SmootherResult rts_smooth(std::span<const estimation::EpochObservations> e, const estimation::AbsoluteModelParams& p,
                                      const estimation::SmootherOptions& opt = {});

enum class SmootherKind { TwoFilter, Rts };

/// smooth (TwoFilter) or rts_smooth (Rts).
inline estimation::SmootherResult smooth_by(SmootherKind kind, std::span<const estimation::EpochObservations> e,
                                            const estimation::AbsoluteModelParams& p,
                                            const estimation::SmootherOptions& opt = {}) {
  return kind == SmootherKind::Rts ? rts_smooth(e, p, opt) : estimation::smooth(e, p, opt);
}

}  // namespace trolley::test
