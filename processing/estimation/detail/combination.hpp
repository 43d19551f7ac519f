#pragma once
// Internal to trolley::estimation: the two-filter combination (5.41)-(5.42) of one epoch.
#include "processing/estimation/detail/kernels.hpp"

namespace trolley::estimation::detail {

/// Combines the forward a-posteriori (x, P) with the backward prediction (xb, Pb) into xs (always),
/// the smoothed sigma ss and covariance Ps (each when given). False when P + Pb is not positive
/// definite (nothing written). See combination.cpp for the factorisation.
bool combine(const StateVector& x, const Cov& P, const StateVector& xb, const Cov& Pb, const AbsoluteModelParams& p,
                         double* __restrict xs, double* __restrict ss, StateMatrix* Ps);

}  // namespace trolley::estimation::detail
