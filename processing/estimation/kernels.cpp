// trolley::estimation — the covariance kernels of the absolute model (detail/kernels.hpp).
#include "processing/estimation/detail/kernels.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "processing/numeric/numeric.hpp"

namespace trolley::estimation::detail {

StateMatrix to_full(const Cov& P) {
  StateMatrix F = StateMatrix::Zero();
  for (int c = 0; c < NR; ++c)
    for (int r = 0; r < NR; ++r) F(kFull[r], kFull[c]) = P(r, c);
  F(kGauge, kGauge) = P.gauge;
  return F;
}


// P := (I + M) P (I + M)^T, exploiting the sparsity of M: rows of A = (I + M) P, then columns of
// A (I + M)^T, both in place (see in_place_ok: every row / column read is still the original).
// M has the fixed pattern kPattern (its first n entries: n = kMEntries for Phi - I, all for Phi^-1 - I),
// which lets the compiler keep the column's entries in registers. Every element accumulates its
// terms in the order of the entries, as the product through copies does. The gauge is untouched
// (M has no entry in its row or column).
template <int n>
TROLLEY_HOT void congruence_fixed(Cov& P, const double* __restrict v) {
  for (int j = 0; j < NR; ++j) {  // rows: element (r, j) of every column j
    double* __restrict col = P.col(j);
#pragma GCC unroll 32
    for (int e = 0; e < n; ++e) col[kPattern.row[e]] += v[e] * col[kPattern.col[e]];
  }
#pragma GCC unroll 32
  for (int e = 0; e < n; ++e) {  // columns
    double* __restrict dst = P.col(kPattern.row[e]);
    const double* __restrict src = P.col(kPattern.col[e]);
    const double ve = v[e];
#pragma GCC ivdep
    for (int i = 0; i < NS; ++i) dst[i] += ve * src[i];
  }
}
void congruence(Cov& P, const Sparse& M) {
  if (M.n == kMEntries) congruence_fixed<kMEntries>(P, M.v);
  else congruence_fixed<kPattern.n>(P, M.v);
}

// Gamma Q Gamma^T, one column of Gamma at a time (Q is diagonal (5.76)), on the fixed pattern.
template <int c>
[[gnu::always_inline]] inline void add_gamma_column(Cov& P, const SparseGamma& G) {
  constexpr int n = kGammaN[c];
  const double q = G.q[c];
  if (q == 0.0) return;
#pragma GCC unroll 7
  for (int a = 0; a < n; ++a)
#pragma GCC unroll 7
    for (int b = 0; b < n; ++b) P.m[kGammaRow[c][a] + NS * kGammaRow[c][b]] += q * G.v[c][a] * G.v[c][b];
}
void add_process_noise(Cov& P, const SparseGamma& G) {
  add_gamma_column<0>(P, G);
  add_gamma_column<1>(P, G);
  add_gamma_column<2>(P, G);
  add_gamma_column<3>(P, G);
  if (G.q[4] != 0.0) P.gauge += G.q[4] * G.gauge_v * G.gauge_v;  // zeta: the gauge alone
  add_gamma_column<5>(P, G);
  add_gamma_column<6>(P, G);
  add_gamma_column<7>(P, G);
}

TROLLEY_HOT void symmetrise(Cov& P) {  // (5.30)-(5.31), in place
#pragma GCC unroll 14
  for (int j = 0; j < NR; ++j)
#pragma GCC unroll 14
    for (int i = 0; i < j; ++i) P(i, j) = P(j, i) = 0.5 * (P(i, j) + P(j, i));
}
void symmetrise(StateMatrix& P) {
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < j; ++i) P(i, j) = P(j, i) = 0.5 * (P(i, j) + P(j, i));
}

Sparse inverse_of(const Sparse& M) {
  Sparse S;
  for (int e = 0; e < M.n; ++e) S.add(M.r[e], M.c[e], -M.v[e]);
  for (int q = 0; q < kSquare.n; ++q) {
    const int a = kSquare.a[q], b = kSquare.b[q];
    S.add(M.r[a], M.c[b], M.v[a] * M.v[b]);
  }
  return S;
}

StateVector deviation(const StateVector& a, const StateVector& b) {
  StateVector d = a - b;
  d(kAzimuth) = numeric::wrap_pi_fmod(d(kAzimuth));
  return d;
}

StateVector apply(const Sparse& M, const StateVector& d) {  // (I + M) d
  StateVector out = d;
  for (int e = 0; e < M.n; ++e) out(kFull[M.r[e]]) += M.v[e] * d(kFull[M.c[e]]);
  return out;
}

TROLLEY_HOT void mirror_upper(Cov& P) {
  double* __restrict m = P.m;
#pragma GCC unroll 14
  for (int j = 0; j < NR; ++j)
#pragma GCC unroll 14
    for (int i = 0; i < j; ++i) m[i * NS + j] = m[j * NS + i];
}

// Joseph form (5.29) for one scalar observation with sparse row h on the coupled states (reduced
// indices idx):
//   P+ = (I - K h^T) P (I - K h^T)^T + K r K^T.
// With u = P h, A = (I - K h^T) P = P - K u^T and w = A h = u - K (h^T u), the product is
//   P+_ij = P_ij - K_i u_j - w_i K_j + r K_i K_j,
// on the upper triangle (mirrored by mirror_upper), so the result is exactly symmetric ((5.31)
// holds by construction). Reads only the upper triangle of P; the whole columns are evaluated
// (straight vector loops), their lower parts are meaningless until the mirror. O(n^2), no
// temporaries. The gauge is untouched (its u and K entries are zero).
template <int j0, int j1, int rows>
[[gnu::always_inline]] inline void joseph_columns(Cov& P, const double* __restrict u, const double* __restrict K,
                                                  const double* __restrict w, const double* __restrict rK) {
#pragma GCC unroll 4
  for (int j = j0; j < j1; ++j) {
    double* __restrict c = P.col(j);
    const double uj = u[j], kj = K[j];
#pragma GCC ivdep
    for (int i = 0; i < rows; ++i) c[i] = c[i] - K[i] * uj - w[i] * kj + rK[i] * kj;
  }
}
TROLLEY_HOT void joseph_scalar(StateVector& x, Cov& P, const int* idx, const double* h, int nh, double innov, double r,
                               double s) {
  alignas(64) double u[NS], K[NS], w[NS], rK[NS];
  for (int i = 0; i < NS; ++i) u[i] = 0.0;
  for (int j = 0; j < nh; ++j) {  // u = P h: column idx down to the diagonal, then row idx
    const int c = idx[j];
    const double* __restrict pc = P.col(c);
    const double hj = h[j];
    for (int i = 0; i <= c; ++i) u[i] += hj * pc[i];
    for (int i = c + 1; i < NR; ++i) u[i] += hj * P.m[i * NS + c];
  }
  double hu = 0.0;
  for (int j = 0; j < nh; ++j) hu += h[j] * u[idx[j]];
  const double inv_s = 1.0 / s;
  for (int i = 0; i < NS; ++i) K[i] = u[i] * inv_s;
  double* __restrict xd = x.data();
  for (int i = 0; i < NR; ++i) xd[kFull[i]] += K[i] * innov;
  for (int i = 0; i < NS; ++i) w[i] = u[i] - K[i] * hu;
  for (int i = 0; i < NS; ++i) rK[i] = r * K[i];
  // Upper triangle only, in whole vectors: column j down to row j rounded up to a multiple of 4.
  joseph_columns<0, 4, 4>(P, u, K, w, rK);
  joseph_columns<4, 8, 8>(P, u, K, w, rK);
  joseph_columns<8, 12, 12>(P, u, K, w, rK);
  static_assert(NR > 12 && NR <= NS, "the blocks of four columns above assume 12 < NR <= 16");
  joseph_columns<12, NR, NS>(P, u, K, w, rK);
}

void joseph_gauge(StateVector& x, Cov& P, double innov, double r, double s) {
  const double u = P.gauge, hu = u;
  const double K = u / s;
  x(kGauge) += K * innov;
  const double w = u - K * hu;
  P.gauge = P.gauge - K * u - w * K + r * K * K;
}

void hold(Cov& P, const AbsoluteModelParams& p) {
  for (int i : {red(kOdometerScale), red(kGradientOffset)}) {
    const bool fixed = i == red(kOdometerScale) ? p.fix_odometer_scale : p.fix_gradient_offset;
    if (!fixed) continue;
    for (int j = 0; j < NR; ++j) P(i, j) = P(j, i) = 0.0;
  }
}
void hold(StateMatrix& P, const AbsoluteModelParams& p) {
  for (int i : {static_cast<int>(kOdometerScale), static_cast<int>(kGradientOffset)}) {
    const bool fixed = i == kOdometerScale ? p.fix_odometer_scale : p.fix_gradient_offset;
    if (!fixed) continue;
    P.row(i).setZero();
    P.col(i).setZero();
  }
}

Cov prior(const StateSigma& s, const AbsoluteModelParams& p) {
  Cov P;
  std::fill(P.m, P.m + NR * NS, 0.0);
  for (int i = 0; i < NR; ++i) P(i, i) = s(kFull[i]) * s(kFull[i]);
  P.gauge = s(kGauge) * s(kGauge);
  hold(P, p);
  return P;
}

void unmask(StateMatrix& A, const AbsoluteModelParams& p) {
  if (p.fix_odometer_scale) A(kOdometerScale, kOdometerScale) = 1.0;
  if (p.fix_gradient_offset) A(kGradientOffset, kGradientOffset) = 1.0;
}

// sqrt of the diagonal in full order: gathered into full order first, then one vector square root.
TROLLEY_HOT void write_sigma(const Cov& P, double* __restrict out) {
  alignas(64) double d[NS] = {};
  for (int i = 0; i < kGauge; ++i) d[i] = P(i, i);
  d[kGauge] = P.gauge;
  for (int i = kGauge + 1; i < N; ++i) d[i] = P(i - 1, i - 1);
  for (int i = 0; i < NS; ++i) d[i] = std::sqrt(std::max(d[i], 0.0));
  std::memcpy(out, d, sizeof(double) * N);
}
StateVector sigma_of(const StateMatrix& P) { return P.diagonal().cwiseMax(0.0).cwiseSqrt(); }

}  // namespace trolley::estimation::detail
