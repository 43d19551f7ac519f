#pragma once
// Internal to trolley::estimation: the absolute model's state transition (5.44)-(5.57), its
// Jacobian (5.58)-(5.64) and Gamma, Q (5.76)-(5.78), and the forward and backward predictions.
#include "processing/estimation/detail/kernels.hpp"

namespace trolley::estimation::detail {

/// f(x) into L.fx and, unless f_only, Phi - I and Gamma, Q at x for a step of dt.
void linearise(const StateVector& x, double dt, const AbsoluteModelParams& p, Linearisation& L, bool f_only = false);
/// Forward step k-1 -> k over dt > 0. With a reference (at k-1) the prediction is linear about it.
void predict_forward(StateVector& x, Cov& P, double dt, const AbsoluteModelParams& p, const StateVector* ref,
                     Linearisation& L);
/// Backward step k+1 -> k (dt = t_{k+1} - t_k > 0): x_k = f^-1(x_{k+1}) (5.36), covariance with
/// Phi := Phi^-1, Gamma := -Phi^-1 Gamma (5.34)-(5.35). ref = reference state at k.
void predict_backward(StateVector& x, Cov& P, double dt, const AbsoluteModelParams& p, const StateVector* ref,
                      Linearisation& L);

}  // namespace trolley::estimation::detail
