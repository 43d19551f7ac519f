#pragma once
// Internal to trolley::estimation (and its tests): the filter passes of the absolute model. One
// forward loop (run_forward) serves forward_filter and smooth (and the tests' RTS reference); the
// backward filter keeps checkpoints from which smooth recomputes its predictions block by block.
//
// The two-filter smoother needs the backward prediction at every epoch. Instead of storing it
// (120 doubles per epoch: 520 MB for 3 h at 50 Hz), the backward pass keeps a
// checkpoint (state, covariance, gate counters) every kBlock epochs and the forward pass
// recomputes one block of backward predictions at a time from it. The backward filter is
// deterministic, so the recomputed predictions are the stored ones exactly.
#include <cstddef>
#include <span>
#include <vector>

#include "processing/estimation/detail/kernels.hpp"
#include "processing/estimation/detail/model.hpp"
#include "processing/estimation/detail/update.hpp"

namespace trolley::estimation::detail {

/// False with r.error for no epochs or epoch times that decrease.
bool check_epochs(std::span<const EpochObservations> e, SmootherResult& r);
/// Sizes an estimate's columns for n epochs (sigma too unless with_sigma is false).
void allocate(Estimates& est, std::size_t n, bool with_sigma = true);
/// A smoother's outputs for n epochs as the options ask (forward, backward, smoothed sigma, covariance).
void allocate_smoother(SmootherResult& res, std::size_t n, const SmootherOptions& opt);
/// SmootherResult::position_gap_s from the forward and backward filters' used position fixes.
void compute_gaps(std::span<const EpochObservations> e, SmootherResult& r);

struct Runner {
  std::span<const EpochObservations> e;
  const AbsoluteModelParams& p;
  const SmootherOptions& opt;
  double l0;
  const StateVector* ref(std::size_t k) const { return opt.reference.size() == e.size() ? &opt.reference[k] : nullptr; }
};

// Epochs per block of recomputed backward predictions: 256 x (15 + 14 x 16 + 1) doubles = 480 KiB
// (padded columns), which stays in the L2 cache between the recomputation and its use; the
// checkpoints cost 1.8 KB per block (4 MB for 3 h at 50 Hz).
constexpr std::size_t kBlock = 256;

/// The backward filter's state at the top of one epoch's step (before the prediction to it).
struct BackwardCheckpoint {
  StateVector x;
  Cov P;
  GateState gate;
};

/// The backward filter; stores its a-posteriori estimates (opt.keep_backward) and, when
/// checkpoints is given, the state at the top of every block (block b covers epochs
/// [b kBlock, min((b + 1) kBlock, n))).
void run_backward(const Runner& R, SmootherResult& res, std::vector<BackwardCheckpoint>* checkpoints);
/// Recomputes the backward predictions of block b from its checkpoint, exactly as run_backward
/// computed them (same operations from the same state); pred_x[k - b kBlock], pred_P[...].
void recompute_block(const Runner& R, const BackwardCheckpoint& cp, std::size_t b, StateVector* pred_x, Cov* pred_P);

/// The forward filter over every epoch, the one loop of the filter passes: prediction (5.25)-(5.26)
/// to epoch k (none at k = 0 or for dt = 0), then the update (5.27)-(5.29). Fills
/// res.forward_used / _rejected / _stats. before_update(k, x, P, M) sees the prediction (M =
/// Phi - I of the step, nullptr without one), after_update(k, x, P) the a-posteriori estimate.
template <class BeforeUpdate, class AfterUpdate>
void run_forward(const Runner& R, SmootherResult& res, BeforeUpdate&& before_update, AfterUpdate&& after_update) {
  const auto e = R.e;
  const AbsoluteModelParams& p = R.p;
  const std::size_t n = e.size();
  res.forward_used.assign(n, 0);
  res.forward_rejected.assign(n, 0);
  UpdateContext ctx{&p, &res.forward_stats, {}, R.l0};
  StateVector x = R.opt.initial_forward.size() == 1 ? R.opt.initial_forward[0] : initial_state_from_data(e, p, false);
  if (p.fix_odometer_scale) x(kOdometerScale) = p.odometer_scale;
  if (p.fix_gradient_offset) x(kGradientOffset) = p.gradient_offset_rad;
  Cov P = prior(p.initial_sigma, p);
  Linearisation L;
  for (std::size_t k = 0; k < n; ++k) {
    const Sparse* M = nullptr;
    if (k > 0) {
      const double dt = (e[k].t - e[k - 1].t).seconds();
      if (dt > 0.0) {
        predict_forward(x, P, dt, p, R.ref(k - 1), L);
        M = &L.M;
      }
      hold(P, p);
    }
    before_update(k, x, P, M);
    update_epoch(ctx, e[k], x, P, res.forward_used[k], res.forward_rejected[k]);
    hold(P, p);
    after_update(k, x, P);
  }
  res.forward_stats.epochs = n;
}

}  // namespace trolley::estimation::detail
