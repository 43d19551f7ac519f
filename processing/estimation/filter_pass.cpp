// trolley::estimation — the filter passes of the absolute model: forward filter, backward
// filter with checkpoints, two-filter smoother (5.41)-(5.42) (detail/filter_pass.hpp).
#include "processing/estimation/detail/filter_pass.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <memory>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "processing/estimation/detail/combination.hpp"
#include "processing/estimation/detail/initial_state.hpp"

namespace trolley::estimation {
namespace detail {

bool check_epochs(std::span<const EpochObservations> e, SmootherResult& r) {
  if (e.empty()) {
    r.error = "no epochs";
    return false;
  }
  for (std::size_t k = 1; k < e.size(); ++k)
    if (e[k].t < e[k - 1].t) {
      r.error = "epoch times decrease at index " + std::to_string(k);
      return false;
    }
  return true;
}

namespace {

// Asks the kernel for transparent huge pages on a large fresh buffer before it is first touched:
// with 4 KiB pages the first touch of the output columns (up to 6 x kStateCount doubles per epoch, 340 MB for
// 3 h at 50 Hz) costs as much as the filtering itself. Only a hint; without it nothing changes.
void advise_huge_pages([[maybe_unused]] void* data, [[maybe_unused]] std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#endif
}

}  // namespace

void allocate(Estimates& est, std::size_t n, bool with_sigma) {
  est.x.resize(N, static_cast<Eigen::Index>(n));  // not value-initialised: every column is written
  est.sigma.resize(N, with_sigma ? static_cast<Eigen::Index>(n) : 0);
  advise_huge_pages(est.x.data(), sizeof(double) * N * n);
  advise_huge_pages(est.sigma.data(), sizeof(double) * static_cast<std::size_t>(est.sigma.size()));
}

void allocate_smoother(SmootherResult& res, std::size_t n, const SmootherOptions& opt) {
  if (opt.keep_forward) allocate(res.forward, n);
  if (opt.keep_backward) allocate(res.backward, n);
  allocate(res.smoothed, n, opt.smoothed_sigma);
  if (opt.store_covariance) res.smoothed_covariance.resize(n);
}

void compute_gaps(std::span<const EpochObservations> e, SmootherResult& r) {
  const std::size_t n = e.size();
  r.position_gap_s = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(n), kInf);
  auto used = [&](std::size_t k) {
    return ((r.forward_used[k] | (r.backward_used.empty() ? 0 : r.backward_used[k])) & kObsPosition) != 0;
  };
  double last = -kInf;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = e[k].t.seconds();
    if (used(k)) last = t;
    r.position_gap_s(static_cast<Eigen::Index>(k)) = t - last;
  }
  double next = kInf;
  for (std::size_t k = n; k-- > 0;) {
    const double t = e[k].t.seconds();
    if (used(k)) next = t;
    auto& g = r.position_gap_s(static_cast<Eigen::Index>(k));
    g = std::min(g, next - t);
  }
}

namespace {

// One backward epoch k: prediction from k+1 (none at the last epoch), then the update. When
// pred_x is given the prediction is written there.
void backward_epoch(const Runner& R, UpdateContext& ctx, std::size_t k, StateVector& x, Cov& P, Linearisation& L,
                    uint8_t& used, uint8_t& rejected, StateVector* pred_x, Cov* pred_P) {
  if (k + 1 < R.e.size()) {
    const double dt = (R.e[k + 1].t - R.e[k].t).seconds();
    if (dt > 0.0) predict_backward(x, P, dt, R.p, R.ref(k), L);
    hold(P, R.p);
  }
  if (pred_x) *pred_x = x, *pred_P = P;
  update_epoch(ctx, R.e[k], x, P, used, rejected);
  hold(P, R.p);
}

}  // namespace

void run_backward(const Runner& R, SmootherResult& res, std::vector<BackwardCheckpoint>* checkpoints) {
  const std::size_t n = R.e.size();
  UpdateContext ctx{&R.p, &res.backward_stats, {}, R.l0};
  StateVector x = R.opt.initial_backward.size() == 1 ? R.opt.initial_backward[0]
                                                     : initial_state_from_data(R.e, R.p, true);
  if (R.p.fix_odometer_scale) x(kOdometerScale) = R.p.odometer_scale;
  if (R.p.fix_gradient_offset) x(kGradientOffset) = R.p.gradient_offset_rad;
  // Linearised about a reference the filter is linear and may start diffuse; as an EKF it needs
  // a weak prior on the states that enter nonlinearly (see default_backward_ekf_sigma).
  Cov P = prior(R.ref(n - 1) ? R.p.diffuse_sigma : R.p.backward_ekf_sigma, R.p);
  Linearisation L;
  res.backward_used.assign(n, 0);
  res.backward_rejected.assign(n, 0);
  if (checkpoints) checkpoints->resize((n + kBlock - 1) / kBlock);
  for (std::size_t k = n; k-- > 0;) {
    if (checkpoints && (k + 1 == n || (k + 1) % kBlock == 0)) (*checkpoints)[k / kBlock] = {x, P, ctx.gate};
    backward_epoch(R, ctx, k, x, P, L, res.backward_used[k], res.backward_rejected[k], nullptr, nullptr);
    const auto kk = static_cast<Eigen::Index>(k);
    if (R.opt.keep_backward) {
      res.backward.x.col(kk) = x;
      write_sigma(P, res.backward.sigma.col(kk).data());
    }
  }
  res.backward_stats.epochs = n;
}

void recompute_block(const Runner& R, const BackwardCheckpoint& cp, std::size_t b, StateVector* pred_x,
                     Cov* pred_P) {
  const std::size_t n = R.e.size();
  FilterStats scratch;  // the counts were taken by run_backward
  UpdateContext ctx{&R.p, &scratch, cp.gate, R.l0};
  StateVector x = cp.x;
  Cov P = cp.P;
  Linearisation L;
  const std::size_t first = b * kBlock, last = std::min(first + kBlock, n) - 1;
  uint8_t used = 0, rejected = 0;
  for (std::size_t k = last + 1; k-- > first;)
    backward_epoch(R, ctx, k, x, P, L, used, rejected, &pred_x[k - first], &pred_P[k - first]);
}

}  // namespace detail

using namespace detail;

SmootherResult forward_filter(std::span<const EpochObservations> e, const AbsoluteModelParams& p,
                              const SmootherOptions& opt) {
  SmootherResult res;
  if (!check_epochs(e, res)) return res;
  const Runner R{e, p, opt, odometer_origin(e)};
  allocate(res.forward, e.size());
  run_forward(R, res, [](std::size_t, const StateVector&, const Cov&, const Sparse*) {},
              [&](std::size_t k, const StateVector& x, const Cov& P) {
                res.forward.x.col(static_cast<Eigen::Index>(k)) = x;
                write_sigma(P, res.forward.sigma.col(static_cast<Eigen::Index>(k)).data());
              });
  res.ok = true;
  return res;
}

SmootherResult smooth(std::span<const EpochObservations> e, const AbsoluteModelParams& p, const SmootherOptions& opt) {
  SmootherResult res;
  if (!check_epochs(e, res)) return res;
  const std::size_t n = e.size();
  const Runner R{e, p, opt, odometer_origin(e)};
  allocate_smoother(res, n, opt);

  // 1. Backward filter, with a checkpoint per block.
  std::vector<BackwardCheckpoint> checkpoints;
  run_backward(R, res, &checkpoints);

  // 2. Forward filter, combined on the fly with the backward prediction of each epoch, which is
  // recomputed one block at a time from the checkpoints.
  std::unique_ptr<StateVector[]> bx(new StateVector[kBlock]);
  std::unique_ptr<Cov[]> bP(new Cov[kBlock]);
  run_forward(R, res, [](std::size_t, const StateVector&, const Cov&, const Sparse*) {},
              [&](std::size_t k, const StateVector& x, const Cov& P) {
                const auto kk = static_cast<Eigen::Index>(k);
                if (opt.keep_forward) {
                  res.forward.x.col(kk) = x;
                  write_sigma(P, res.forward.sigma.col(kk).data());
                }
                if (k % kBlock == 0) recompute_block(R, checkpoints[k / kBlock], k / kBlock, bx.get(), bP.get());
                const std::size_t kb = k % kBlock;
                StateMatrix* Ps = opt.store_covariance ? &res.smoothed_covariance[k] : nullptr;
                double* ss = opt.smoothed_sigma ? res.smoothed.sigma.col(kk).data() : nullptr;
                if (!combine(x, P, bx[kb], bP[kb], p, res.smoothed.x.col(kk).data(), ss, Ps)) {
                  // cannot happen for PD covariances; keep the forward estimate, and count it
                  ++res.combination_failures;
                  res.smoothed.x.col(kk) = x;
                  if (ss) write_sigma(P, ss);
                  if (Ps) *Ps = to_full(P);
                }
              });
  compute_gaps(e, res);
  res.ok = true;
  return res;
}

}  // namespace trolley::estimation
