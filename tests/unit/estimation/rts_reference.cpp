#include "tests/unit/estimation/rts_reference.hpp"

#include <Eigen/Cholesky>

#include <vector>

#include "processing/estimation/detail/filter_pass.hpp"
#include "processing/estimation/detail/initial_state.hpp"
#include "processing/numeric/numeric.hpp"

namespace trolley::test {

using namespace estimation;
using namespace estimation::detail;

SmootherResult rts_smooth(std::span<const EpochObservations> e, const AbsoluteModelParams& p, const SmootherOptions& opt) {
  SmootherResult res;
  if (!check_epochs(e, res)) return res;
  const std::size_t n = e.size();
  const Runner R{e, p, opt, odometer_origin(e)};
  allocate_smoother(res, n, opt);
  run_backward(R, res, nullptr);
  std::vector<StateVector> fx_post(n), fx_pred(n);
  std::vector<StateMatrix> fP_post(n), fP_pred(n);
  std::vector<Sparse> phi(n);  // phi[k]: Phi - I from k to k + 1 (n = 0: no step)
  run_forward(
      R, res,
      [&](std::size_t k, const StateVector& x, const Cov& P, const Sparse* M) {
        if (k > 0) {
          if (M) phi[k - 1] = *M;
          else phi[k - 1].n = 0;
        }
        fx_pred[k] = x, fP_pred[k] = to_full(P);
      },
      [&](std::size_t k, const StateVector& x, const Cov& P) {
        if (opt.keep_forward) {
          res.forward.x.col(static_cast<Eigen::Index>(k)) = x;
          write_sigma(P, res.forward.sigma.col(static_cast<Eigen::Index>(k)).data());
        }
        fx_post[k] = x, fP_post[k] = to_full(P);
      });
  // Rauch-Tung-Striebel: G = P_k Phi^T (P_{k+1}^-)^-1.
  StateVector xs = fx_post[n - 1];
  StateMatrix Pss = fP_post[n - 1];
  auto write = [&](std::size_t k) {
    res.smoothed.x.col(static_cast<Eigen::Index>(k)) = xs;
    if (opt.smoothed_sigma) res.smoothed.sigma.col(static_cast<Eigen::Index>(k)) = sigma_of(Pss);
    if (opt.store_covariance) res.smoothed_covariance[k] = Pss;
  };
  write(n - 1);
  for (std::size_t k = n - 1; k-- > 0;) {
    StateMatrix Pp = fP_pred[k + 1];
    unmask(Pp, p);
    const Eigen::LLT<StateMatrix> llt(Pp);
    // Phi P_k (Phi = I + M), then G^T = Pp^-1 Phi P_k.
    StateMatrix PhiP = fP_post[k];
    for (int q = 0; q < phi[k].n; ++q) PhiP.row(kFull[phi[k].r[q]]) += phi[k].v[q] * fP_post[k].row(kFull[phi[k].c[q]]);
    const StateMatrix G = llt.solve(PhiP).transpose();
    StateVector d = xs - fx_pred[k + 1];
    d(kAzimuth) = numeric::wrap_pi_fmod(d(kAzimuth));
    xs = fx_post[k] + G * d;
    Pss = fP_post[k] + G * (Pss - fP_pred[k + 1]) * G.transpose();
    symmetrise(Pss);
    hold(Pss, p);
    write(k);
  }
  compute_gaps(e, res);
  res.ok = true;
  return res;
}

}  // namespace trolley::test
