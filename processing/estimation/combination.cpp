// trolley::estimation — the two-filter combination of the absolute model (detail/combination.hpp).
#include "processing/estimation/detail/combination.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "processing/numeric/numeric.hpp"

namespace trolley::estimation::detail {


// Two-filter combination (5.41)-(5.42) of the forward a-posteriori estimate (x, P) with the
// backward prediction (xb, Pb) at one epoch: with A = P + Pb = L D L^T (L unit lower triangular,
// D diagonal; no square roots, no divisions in the solves),
//   x_s = x + P y,  y = A^-1 d = L^-T D^-1 L^-1 d,  d = xb - x,
//   P_s = P - W^T D^-1 W,  W = L^-1 P,
// the gauge separately (its A is a scalar). x_s = x + W^T D^-1 (L^-1 d) would save a solve, but
// x_s would then depend on whether sigma is wanted; this way it does not
// (SmootherOptions::smoothed_sigma). W is computed only when ss or Ps is given (the sigma /
// covariance are written there). Writes x_s always. Returns false when A is not positive
// definite (then nothing is written). Small fixed-size loops: at 14 x 14 the kernel is bound by
// the latency of its chain of pivots, which L D L^T shortens by the square root.
TROLLEY_HOT bool combine(const StateVector& x, const Cov& P, const StateVector& xb, const Cov& Pb, const AbsoluteModelParams& p,
             double* __restrict xs, double* __restrict ss, StateMatrix* Ps) {
  alignas(64) double A[NR * NS];
  for (int i = 0; i < NR * NS; ++i) A[i] = P.m[i] + Pb.m[i];
  if (p.fix_odometer_scale) A[red(kOdometerScale) * (NS + 1)] = 1.0;  // unmask
  if (p.fix_gradient_offset) A[red(kGradientOffset) * (NS + 1)] = 1.0;
  const double Ag = P.gauge + Pb.gauge;
  if (!(Ag > 0.0)) return false;
  StateVector d = xb - x;
  d(kAzimuth) = numeric::wrap_pi_fmod(d(kAzimuth));
  if (p.fix_odometer_scale) d(kOdometerScale) = 0.0;
  if (p.fix_gradient_offset) d(kGradientOffset) = 0.0;
  alignas(64) double y[NS];
  for (int i = 0; i < NS; ++i) y[i] = i < NR ? d(kFull[i]) : 0.0;
  // W = L^-1 P (row i of P is its column i), only when the sigma or covariance is wanted.
  const bool want_w = ss || Ps;
  alignas(64) double W[NR][NS];
  if (want_w) std::memcpy(W, P.m, sizeof W);
  // L D L^T, right-looking on whole columns: Lc[j] = column j of L below the diagonal (zero
  // elsewhere), Lr[i] = row i of L left of the diagonal (zero elsewhere), invd = D^-1. The
  // forward solves L z = d (in y) and L W = P run in the same loop, right-looking as well: once
  // pivot j is known, its final row is subtracted from all rows below. Independent of the pivot
  // chain, they fill its latency.
  alignas(64) double Lc[NR][NS], Lr[NR][NS], invd[NS];
  for (int i = 0; i < NR; ++i)
    for (int c = 0; c < NS; ++c) Lr[i][c] = 0.0;
  for (int j = 0; j < NR; ++j) {
    const double* __restrict cj = A + j * NS;
    const double djj = cj[j];
    if (!(djj > 0.0)) return false;
    const double inv = 1.0 / djj;
    invd[j] = inv;
    alignas(64) double uj[NS];  // column j of L D below the diagonal
    for (int i = 0; i < NS; ++i) {
      uj[i] = i > j ? cj[i] : 0.0;
      Lc[j][i] = uj[i] * inv;
    }
    for (int c = j + 1; c < NR; ++c) {
      double* __restrict cc = A + c * NS;
      const double l = Lc[j][c];
      Lr[c][j] = l;
#pragma GCC ivdep
      for (int i = 0; i < NS; ++i) cc[i] -= l * uj[i];
    }
    const double zj = y[j];  // L z = d
    for (int i = 0; i < NS; ++i) y[i] -= zj * Lc[j][i];
    if (want_w)  // L W = P
      for (int c = j + 1; c < NR; ++c) {
        const double l = Lc[j][c];
#pragma GCC ivdep
        for (int i = 0; i < NS; ++i) W[c][i] -= l * W[j][i];
      }
  }
  const double lg = std::sqrt(Ag);
  const double yg = d(kGauge) / lg / lg;
  xs[kGauge] = x(kGauge) + P.gauge * yg;
  for (int i = 0; i < NS; ++i) y[i] *= invd[i < NR ? i : 0];  // D^-1 z
  for (int k = NR - 1; k >= 0; --k) {  // L^T y = D^-1 z, column k of L^T = row k of L
    const double yk = y[k];
    for (int i = 0; i < NS; ++i) y[i] -= yk * Lr[k][i];
  }
  alignas(64) double dx[NS] = {};
  for (int j = 0; j < NR; ++j) {  // P y, column by column
    const double* __restrict pj = P.col(j);
    for (int i = 0; i < NS; ++i) dx[i] += pj[i] * y[j];
  }
  for (int i = 0; i < NR; ++i) xs[kFull[i]] = x(kFull[i]) + dx[i];
  if (!want_w) return true;
  alignas(64) double sq[NS];  // diag(W^T D^-1 W)
  for (int c = 0; c < NS; ++c) sq[c] = 0.0;
  for (int i = 0; i < NR; ++i) {
    const double di = invd[i];
    for (int c = 0; c < NS; ++c) sq[c] += W[i][c] * W[i][c] * di;
  }
  const double wg = P.gauge / lg;
  if (ss) {  // gathered into full order, then one vector square root
    alignas(64) double v[NS] = {};
    for (int i = 0; i < kGauge; ++i) v[i] = P(i, i) - sq[i];
    v[kGauge] = P.gauge - wg * wg;
    for (int i = kGauge + 1; i < N; ++i) v[i] = P(i - 1, i - 1) - sq[i - 1];
    for (int i = 0; i < NS; ++i) v[i] = std::sqrt(std::max(v[i], 0.0));
    std::memcpy(ss, v, sizeof(double) * N);
  }
  if (Ps) {
    Ps->setZero();
    for (int a = 0; a < NR; ++a)
      for (int b = 0; b <= a; ++b) {
        double dot = 0.0;
        for (int i = 0; i < NR; ++i) dot += W[i][a] * W[i][b] * invd[i];
        (*Ps)(kFull[a], kFull[b]) = (*Ps)(kFull[b], kFull[a]) = P(a, b) - dot;
      }
    (*Ps)(kGauge, kGauge) = P.gauge - wg * wg;
  }
  return true;
}

}  // namespace trolley::estimation::detail
