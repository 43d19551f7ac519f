// trolley::estimation — the absolute model (thesis 5.4.3, 13 states + the wheel curvature bias +
// the odometer path): EKF forward and backward filters, two-filter and RTS smoothers. See
// absolute_model.hpp for the equations and deviations.
//
// Implementation notes (performance, issue 7):
// - The gauge s (state 9) is structurally uncoupled: Phi (5.58) has no entry in its row or column,
//   Gamma's zeta column touches only it, its observation (5.69) only it. Its covariance row and
//   column therefore stay exactly zero off the diagonal, and the filters carry it as a scalar next
//   to a dense 14 x 14 covariance of the other states (Cov), stored column-major with a column
//   stride of 16 doubles (whole AVX2 / AVX-512 vectors; the 2 padding rows are zero). Every
//   operation on the 14 x 14 block is the one on the 15 x 15 matrix with the zero terms left out;
//   since session 3 the kernels contract products into FMAs, reorder sums and evaluate the Joseph
//   update on the upper triangle only, so the numbers equal the plain evaluation to rounding (test
//   FiltersAndSmootherMatchDenseReference compares with a dense Eigen reference).
// - The two-filter smoother needs the backward prediction at every epoch. Instead of storing it
//   (120 doubles per epoch: 520 MB for 3 h at 50 Hz), the backward pass keeps a checkpoint (state,
//   covariance, gate counters) every kBlock epochs and the forward pass recomputes one block of
//   backward predictions at a time from it. The backward filter is deterministic, so the
//   recomputed predictions are the stored ones exactly.
#include "processing/estimation/absolute_model.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace trolley::estimation {
namespace {

constexpr int N = kStateCount;
constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Hot 14 x 14 kernels get AVX-512 and AVX2 + FMA clones next to the portable one (chosen at load
// time). The clones contract a * b + c into FMAs where the portable one rounds twice: results agree
// to rounding, not bit for bit (test FiltersAndSmootherMatchDenseReference bounds the difference).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define TROLLEY_HOT __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define TROLLEY_HOT
#endif

// ---- the reduced covariance ----------------------------------------------------------------------

constexpr int NR = N - 1;  // coupled states: all but the gauge (reduced indices 0..12)
// Column stride of the reduced covariance: 13 rounded up to whole 4-double (AVX2) vectors. The
// padding rows 13..15 are zero and stay zero (every kernel adds multiples of zero to them).
constexpr int NS = 16;
// Reduced index of each full state (-1: the gauge) and back.
constexpr int kRed[N] = {0, 1, 2, 3, 4, 5, 6, 7, 8, -1, 9, 10, 11, 12, 13};
constexpr int kFull[NR] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 10, 11, 12, 13, 14};
constexpr int red(State s) { return kRed[s]; }

// Covariance of the 15 states: dense 14 x 14 block (column-major) of the coupled states and the
// gauge variance; the gauge's covariances with the others are zero by construction.
struct Cov {
  alignas(64) double m[NR * NS];
  double gauge;
  double& operator()(int r, int c) { return m[c * NS + r]; }
  double operator()(int r, int c) const { return m[c * NS + r]; }
  double* col(int c) { return m + c * NS; }
  const double* col(int c) const { return m + c * NS; }
};

StateMatrix to_full(const Cov& P) {
  StateMatrix F = StateMatrix::Zero();
  for (int c = 0; c < NR; ++c)
    for (int r = 0; r < NR; ++r) F(kFull[r], kFull[c]) = P(r, c);
  F(kGauge, kGauge) = P.gauge;
  return F;
}

// Phi - I as a short list of (row, col, value) in reduced indices: 13 entries for (5.58), up to
// 4 more for Phi^-1.
struct Sparse {
  int n = 0;
  int r[32];
  int c[32];
  double v[32];
  void add(int rr, int cc, double vv) {
    r[n] = rr;
    c[n] = cc;
    v[n] = vv;
    ++n;
  }
};

// Gamma (5.78) columns, sparse: per column the rows (reduced) and values, and the column's
// variance. Column 4 (zeta) acts on the gauge alone: its value is kept in gauge_v. Column 7 is
// the wheel curvature bias's random walk (not in (5.78)).
// The fixed pattern: rows (reduced) of each column in the order linearise adds them.
constexpr int kGammaColumns = 8;
constexpr int kGammaN[kGammaColumns] = {7, 4, 2, 2, 0, 2, 1, 1};
constexpr int kGammaRow[kGammaColumns][7] = {{red(kEasting), red(kNorthing), red(kChainage), red(kSpeed), red(kAzimuth), red(kHeight),
                                  red(kOdometerPath)},
                                 {red(kEasting), red(kNorthing), red(kAzimuth), red(kCurvature)},
                                 {red(kCantAngle), red(kCantRate)},
                                 {red(kOdometerScale), red(kOdometerPath)},
                                 {},
                                 {red(kHeight), red(kGradient)},
                                 {red(kGradientOffset)},
                                 {red(kCurvatureBias)}};
struct SparseGamma {
  int n[kGammaColumns] = {};
  double v[kGammaColumns][7];
  double q[kGammaColumns] = {};
  double gauge_v = 0.0;
  void add(int col, [[maybe_unused]] int row, double val) {
    assert(row == kGammaRow[col][n[col]]);
    v[col][n[col]] = val;
    ++n[col];
  }
};

// The fixed sparsity pattern of Phi - I (5.58)-(5.64) in reduced indices, in the order linearise
// writes it: row, column.
// The last two are the odometer path's (o += mu v dt, not in the thesis, see the header).
constexpr int kMEntries = 15;
constexpr int kMRow[kMEntries] = {red(kEasting),   red(kEasting),   red(kEasting),   red(kNorthing), red(kNorthing),
                                  red(kNorthing),  red(kChainage),  red(kAzimuth),   red(kAzimuth),  red(kCantAngle),
                                  red(kCantAngle), red(kHeight),    red(kHeight),    red(kOdometerPath), red(kOdometerPath)};
constexpr int kMCol[kMEntries] = {red(kSpeed),     red(kAzimuth),   red(kCurvature), red(kSpeed),    red(kAzimuth),
                                  red(kCurvature), red(kSpeed),     red(kSpeed),     red(kCurvature), red(kSpeed),
                                  red(kCantRate),  red(kSpeed),     red(kGradient),  red(kSpeed),    red(kOdometerScale)};
// The entries (a, b) of M^2 in Phi^-1 - I = -M + M^2: pairs with col(a) = row(b), a-major.
struct EntryPairs {
  int n = 0;
  int a[16] = {};
  int b[16] = {};
};
constexpr EntryPairs square_pairs() {
  EntryPairs p;
  for (int a = 0; a < kMEntries; ++a)
    for (int b = 0; b < kMEntries; ++b)
      if (kMCol[a] == kMRow[b]) p.a[p.n] = a, p.b[p.n] = b, ++p.n;
  return p;
}
constexpr EntryPairs kSquare = square_pairs();
static_assert(kMEntries + kSquare.n <= 32, "Phi^-1 - I must fit a Sparse");
// The pattern of Phi^-1 - I: the 13 entries of M, then the kSquare entries of M^2 (inverse_of).
struct Pattern {
  int n = 0;
  int row[32] = {};
  int col[32] = {};
};
constexpr Pattern inverse_pattern() {
  Pattern p;
  for (int e = 0; e < kMEntries; ++e) p.row[p.n] = kMRow[e], p.col[p.n++] = kMCol[e];
  for (int q = 0; q < kSquare.n; ++q) p.row[p.n] = kMRow[kSquare.a[q]], p.col[p.n++] = kMCol[kSquare.b[q]];
  return p;
}
constexpr Pattern kPattern = inverse_pattern();  // its first kMEntries are the pattern of M
// congruence() works in place: no entry of M or of Phi^-1 - I reads a row (column) that an earlier
// entry wrote, nor its own. Then (I + M) P (I + M)^T in place equals the product through copies.
constexpr bool in_place_ok() {
  for (int e = 0; e < kPattern.n; ++e)
    for (int f = 0; f <= e; ++f)
      if (kPattern.row[f] == kPattern.col[e]) return false;
  return true;
}
static_assert(in_place_ok(), "the pattern of Phi - I no longer allows the in-place congruence");

struct Linearisation {
  StateVector fx;  // f(x)
  Sparse M;        // Phi - I
  SparseGamma G;
};

// f(x) into L.fx and, unless f_only, Phi - I and Gamma, Q at x.
void linearise(const StateVector& x, double dt, const AbsoluteModelParams& p, Linearisation& L, bool f_only = false) {
  const double v = x(kSpeed), tau = x(kAzimuth), kap = x(kCurvature), np = x(kCantRate), al = x(kGradient);
  const double st = std::sin(tau), ct = std::cos(tau), sa = std::sin(al), ca = std::cos(al);
  const double dt2 = dt * dt, dt3 = dt2 * dt;
  StateVector& f = L.fx;
  f = x;
  f(kEasting) += v * st * dt + 0.5 * v * v * kap * ct * dt2;   // (5.45)
  f(kNorthing) += v * ct * dt - 0.5 * v * v * kap * st * dt2;  // (5.46)
  f(kChainage) += v * dt;                                      // (5.47)
  f(kAzimuth) += kap * v * dt;                                 // (5.49)
  f(kCantAngle) += np * v * dt;                                // (5.51)
  f(kHeight) += v * sa * dt;                                   // (5.55)
  f(kOdometerPath) += x(kOdometerScale) * v * dt;              // o' = mu v (replaces (5.67)'s mu (l - l0))
  if (f_only) return;
  Sparse& M = L.M;  // (5.58)-(5.64), in the order of kMRow / kMCol
  const double m[kMEntries] = {st * dt + v * kap * ct * dt2,
                               v * ct * dt - 0.5 * v * v * kap * st * dt2,
                               0.5 * v * v * ct * dt2,
                               ct * dt - v * kap * st * dt2,
                               -v * st * dt - 0.5 * v * v * kap * ct * dt2,
                               -0.5 * v * v * st * dt2,
                               dt,
                               kap * dt,
                               v * dt,
                               np * dt,
                               v * dt,
                               sa * dt,
                               v * ca * dt,
                               x(kOdometerScale) * dt,
                               v * dt};
  M.n = 0;
  for (int e = 0; e < kMEntries; ++e) M.add(kMRow[e], kMCol[e], m[e]);
  // Gamma (re-derived (5.78), see header) and Q (5.76) scaled to the reference interval.
  SparseGamma& G = L.G;
  for (int c = 0; c < kGammaColumns; ++c) G.n[c] = 0;
  const double adt = std::fabs(dt);
  const double scale = p.reference_interval_s > 0.0 && adt > 0.0 ? p.reference_interval_s / adt : 1.0;
  const ProcessNoise& q = p.process;
  const double vdt = v * dt;
  G.add(0, red(kEasting), 0.5 * st * dt2);
  G.add(0, red(kNorthing), 0.5 * ct * dt2);
  G.add(0, red(kChainage), 0.5 * dt2);
  G.add(0, red(kSpeed), dt);
  G.add(0, red(kAzimuth), 0.5 * kap * dt2);
  G.add(0, red(kHeight), 0.5 * sa * dt2);
  G.add(0, red(kOdometerPath), 0.5 * x(kOdometerScale) * dt2);
  G.q[0] = q.tangential_accel_m_s2 * q.tangential_accel_m_s2 * scale;
  G.add(1, red(kEasting), ct * v * v * v * dt3 / 6.0);
  G.add(1, red(kNorthing), -st * v * v * v * dt3 / 6.0);
  G.add(1, red(kAzimuth), 0.5 * v * v * dt2);
  G.add(1, red(kCurvature), vdt);
  G.q[1] = q.curvature_rate_per_m2 * q.curvature_rate_per_m2 * scale;
  G.add(2, red(kCantAngle), 0.5 * v * v * dt2);
  G.add(2, red(kCantRate), vdt);
  G.q[2] = q.cant_second_derivative_rad_m2 * q.cant_second_derivative_rad_m2 * scale;
  G.add(3, red(kOdometerScale), vdt);
  G.add(3, red(kOdometerPath), 0.5 * v * v * dt2);  // o gains the walk of mu over the step
  G.q[3] = p.fix_odometer_scale ? 0.0 : q.odometer_scale_rate_per_m * q.odometer_scale_rate_per_m * scale;
  G.gauge_v = vdt;  // zeta: s += v dt
  G.q[4] = q.gauge_rate_m_per_m * q.gauge_rate_m_per_m * scale;
  G.add(5, red(kHeight), 0.5 * v * v * ca * dt2);
  G.add(5, red(kGradient), vdt);
  G.q[5] = q.vertical_curvature_per_m * q.vertical_curvature_per_m * scale;
  G.add(6, red(kGradientOffset), vdt);
  G.q[6] = p.fix_gradient_offset ? 0.0 : q.gradient_offset_rate_rad_m * q.gradient_offset_rate_rad_m * scale;
  G.add(7, red(kCurvatureBias), 1.0);  // a walk per sqrt(m) of path: variance sigma^2 |v dt|
  G.q[7] = q.curvature_bias_per_m_sqrt_m * q.curvature_bias_per_m_sqrt_m * std::fabs(vdt);
}

// P := (I + M) P (I + M)^T, exploiting the sparsity of M: rows of A = (I + M) P, then columns of
// A (I + M)^T, both in place (see in_place_ok: every row / column read is still the original).
// M has the fixed pattern kPattern (its first n entries: n = 13 for Phi - I, all for Phi^-1 - I),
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

// (I + M)^-1 - I = -M + M^2 (M is nilpotent with M^3 = 0 for (5.58)); M as linearise writes it.
Sparse inverse_of(const Sparse& M) {
  Sparse S;
  for (int e = 0; e < M.n; ++e) S.add(M.r[e], M.c[e], -M.v[e]);
  for (int q = 0; q < kSquare.n; ++q) {
    const int a = kSquare.a[q], b = kSquare.b[q];
    S.add(M.r[a], M.c[b], M.v[a] * M.v[b]);
  }
  return S;
}

double wrap_pi(double a);

// a - b with the azimuth difference taken to (-pi, pi]: states on different branches of the
// azimuth (a backward start from atan2 at -3.1 rad, a reference that ran on to +3.2 rad) are
// 0.08 rad apart, not 2 pi. Every deviation from a linearisation reference goes through here.
StateVector deviation(const StateVector& a, const StateVector& b) {
  StateVector d = a - b;
  d(kAzimuth) = wrap_pi(d(kAzimuth));
  return d;
}

StateVector apply(const Sparse& M, const StateVector& d) {  // (I + M) d
  StateVector out = d;
  for (int e = 0; e < M.n; ++e) out(kFull[M.r[e]]) += M.v[e] * d(kFull[M.c[e]]);
  return out;
}

double wrap_pi(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

// ---- measurement updates ---------------------------------------------------------------------

// Within the measurement update of one epoch only the upper triangle of the 14 x 14 block is kept
// current (Joseph updates write it, everything in between reads it through `upper`); the lower
// triangle is restored by mirror_upper at the end of the epoch's update, before anything reads
// whole rows or columns again.
inline double upper(const Cov& P, int i, int j) { return i <= j ? P(i, j) : P(j, i); }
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

// The same for the gauge observation (5.69), h = 1 on the gauge alone: only the scalar changes.
void joseph_gauge(StateVector& x, Cov& P, double innov, double r, double s) {
  const double u = P.gauge, hu = u;
  const double K = u / s;
  x(kGauge) += K * innov;
  const double w = u - K * hu;
  P.gauge = P.gauge - K * u - w * K + r * K * K;
}

struct GateState {
  int consecutive[kObservationGroups] = {};
};

enum class Verdict { Use, Reject, Force };

Verdict gate(const Gating& g, GateState& gs, int group, double d2, int dof) {
  if (!std::isfinite(d2)) return Verdict::Reject;
  if (!g.enabled) return Verdict::Use;
  const double thr = dof == 1 ? g.chi2_1dof : dof == 2 ? g.chi2_2dof : g.chi2_3dof;
  if (d2 <= thr) {
    gs.consecutive[group] = 0;
    return Verdict::Use;
  }
  if (g.reset_after > 0 && ++gs.consecutive[group] > g.reset_after) {
    gs.consecutive[group] = 0;
    return Verdict::Force;
  }
  return Verdict::Reject;
}

int bit_index(uint8_t bit) { return group_index(static_cast<ObservationBits>(bit)); }  // bit > 0

struct UpdateContext {
  const AbsoluteModelParams* p;
  FilterStats* stats;
  GateState gate;
  double l0 = 0.0;
};

void count(UpdateContext& c, uint8_t bit, Verdict v, uint8_t& used, uint8_t& rejected) {
  const int i = bit_index(bit);
  if (v == Verdict::Reject) {
    ++c.stats->rejected[i];
    rejected = static_cast<uint8_t>(rejected | bit);
  } else {
    ++c.stats->used[i];
    if (v == Verdict::Force) ++c.stats->forced[i];
    used = static_cast<uint8_t>(used | bit);
  }
}

// Innovation statistics of an accepted observation group (see InnovationStats).
void record_innovation(UpdateContext& c, uint8_t bit, double z, double d2, int dof) {
  InnovationStats& s = c.stats->innovation[bit_index(bit)];
  ++s.count;
  s.sum_z += z;
  s.sum_d2_per_dof += d2 / dof;
}

// One scalar group: innovation, gate, Joseph update. idx are reduced indices; gauge = the gauge
// observation (its own scalar).
void scalar_group(UpdateContext& c, StateVector& x, Cov& P, uint8_t bit, const int* idx, const double* h, int nh,
                  double innov, double sigma, uint8_t& used, uint8_t& rejected, bool gauge = false) {
  if (!std::isfinite(innov) || !(sigma > 0.0) || !std::isfinite(sigma)) return;
  const double r = sigma * sigma;
  double hph = 0.0;
  if (gauge) {
    hph = P.gauge;
  } else {
    for (int a = 0; a < nh; ++a)
      for (int b = 0; b < nh; ++b) hph += h[a] * upper(P, idx[a], idx[b]) * h[b];
  }
  const double s = hph + r;
  const double d2 = innov * innov / s;
  const Verdict v = gate(c.p->gating, c.gate, bit_index(bit), d2, 1);
  count(c, bit, v, used, rejected);
  if (v == Verdict::Reject) return;
  record_innovation(c, bit, innov / std::sqrt(s), d2, 1);
  if (gauge) joseph_gauge(x, P, innov, r, s);
  else joseph_scalar(x, P, idx, h, nh, innov, r, s);
}

// Every observation is linear in the state (the odometer since the path state o): no
// linearisation reference is needed.
void update_epoch(UpdateContext& c, const EpochObservations& o, StateVector& x, Cov& P, uint8_t& used,
                  uint8_t& rejected) {
  const AbsoluteModelParams& p = *c.p;
  used = rejected = 0;
  // Position block (5.65), (5.66), (5.70) with the covariance (5.74).
  const bool has_pos = (o.mask & kObsPosition) != 0, has_h = (o.mask & kObsHeight) != 0;
  if (has_pos || has_h) {
    int idx[3], ridx[3];
    double z[3];
    int m = 0;
    if (has_pos) {
      idx[m] = kEasting, z[m++] = o.E_m;
      idx[m] = kNorthing, z[m++] = o.N_m;
    }
    if (has_h) idx[m] = kHeight, z[m++] = o.H_m;
    for (int a = 0; a < m; ++a) ridx[a] = kRed[idx[a]];
    Eigen::Matrix3d Rc = Eigen::Matrix3d::Identity();
    double var[3] = {o.var_E_m2, o.var_N_m2, o.var_H_m2};
    int vi[3];
    m = 0;
    if (has_pos) vi[m++] = 0, vi[m++] = 1;
    if (has_h) vi[m++] = 2;
    const double cov[3][3] = {{o.var_E_m2, o.cov_EN_m2, o.cov_EH_m2},
                              {o.cov_EN_m2, o.var_N_m2, o.cov_NH_m2},
                              {o.cov_EH_m2, o.cov_NH_m2, o.var_H_m2}};
    bool ok = true;
    for (int a = 0; a < m; ++a) {
      ok = ok && var[vi[a]] > 0.0 && std::isfinite(var[vi[a]]) && std::isfinite(z[a]);
      for (int b = 0; b < m; ++b) Rc(a, b) = cov[vi[a]][vi[b]];
    }
    const auto Rm = Rc.topLeftCorner(m, m);
    Eigen::LLT<Eigen::Matrix3d> llt_r;
    Eigen::Matrix3d Rfull = Eigen::Matrix3d::Identity();
    Rfull.topLeftCorner(m, m) = Rm;
    llt_r.compute(Rfull);
    ok = ok && llt_r.info() == Eigen::Success;
    if (ok) {
      Eigen::Vector3d nu = Eigen::Vector3d::Zero();
      for (int a = 0; a < m; ++a) nu(a) = z[a] - x(idx[a]);
      Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
      for (int a = 0; a < m; ++a)
        for (int b = 0; b < m; ++b) S(a, b) = upper(P, ridx[a], ridx[b]) + Rm(a, b);
      const Eigen::LLT<Eigen::Matrix3d> llt_s(S);
      const double d2 = llt_s.info() == Eigen::Success ? nu.dot(llt_s.solve(nu)) : kInf;
      const uint8_t bit = has_pos ? kObsPosition : kObsHeight;
      const Verdict v = gate(p.gating, c.gate, bit_index(bit), d2, m);
      count(c, bit, v, used, rejected);
      if (has_pos && has_h) {  // the height rides with the position group; count it too
        const int hi = bit_index(kObsHeight);
        if (v == Verdict::Reject) ++c.stats->rejected[hi], rejected |= kObsHeight;
        else ++c.stats->used[hi], used |= kObsHeight;
      }
      if (v != Verdict::Reject) {
        // A height alone is a scalar group: nu / sqrt(S) is defined.
        record_innovation(c, bit, has_pos ? 0.0 : nu(0) / std::sqrt(S(0, 0)), d2, m);
        // Decorrelate with L^-1 (R = L L^T): rows of L^-1 H, unit variance, processed in turn.
        const Eigen::Matrix3d L = llt_r.matrixL();
        const Eigen::Matrix3d Li = L.triangularView<Eigen::Lower>().solve(Eigen::Matrix3d::Identity());
        for (int a = 0; a < m; ++a) {
          Eigen::Vector3d nu_cur = Eigen::Vector3d::Zero();
          for (int b = 0; b < m; ++b) nu_cur(b) = z[b] - x(idx[b]);
          double innov = 0.0, h[3];
          for (int b = 0; b <= a; ++b) {
            h[b] = Li(a, b);
            innov += Li(a, b) * nu_cur(b);
          }
          double hph = 0.0;
          for (int i = 0; i <= a; ++i)
            for (int j = 0; j <= a; ++j) hph += h[i] * upper(P, ridx[i], ridx[j]) * h[j];
          joseph_scalar(x, P, ridx, h, a + 1, innov, 1.0, hph + 1.0);
        }
      }
    }
  }
  // Odometer: l_odo = l0 + o, o the odometer path state (for a constant mu the thesis's (5.67)
  // l_odo = l0 + mu (l - l0); see the header). Linear.
  if (o.mask & kObsOdometer) {
    const int idx[1] = {red(kOdometerPath)};
    const double h[1] = {1.0};
    const double sg = o.sigma_odometer_m > 0 ? o.sigma_odometer_m : p.noise.odometer_m;
    scalar_group(c, x, P, kObsOdometer, idx, h, 1, o.odometer_m - (c.l0 + x(kOdometerPath)), sg, used, rejected);
  }
  if (o.mask & kObsCant) {  // (5.68)
    const int idx[1] = {red(kCantAngle)};
    const double h[1] = {1.0};
    const double sg = o.sigma_beta_rad > 0 ? o.sigma_beta_rad : p.noise.beta_rad;
    scalar_group(c, x, P, kObsCant, idx, h, 1, o.beta_rad - x(kCantAngle), sg, used, rejected);
  }
  if (o.mask & kObsGauge) {  // (5.69)
    const double sg = o.sigma_gauge_m > 0 ? o.sigma_gauge_m : p.noise.gauge_m;
    scalar_group(c, x, P, kObsGauge, nullptr, nullptr, 0, o.gauge_m - x(kGauge), sg, used, rejected, true);
  }
  if (o.mask & kObsCurvature) {  // wheel curvature kappa + b_kappa (see kObsCurvature)
    const int idx[2] = {red(kCurvature), red(kCurvatureBias)};
    const double h[2] = {1.0, 1.0};
    const double sg = o.sigma_kappa_per_m > 0 ? o.sigma_kappa_per_m : p.noise.curvature_per_m;
    scalar_group(c, x, P, kObsCurvature, idx, h, 2, o.kappa_per_m - (x(kCurvature) + x(kCurvatureBias)), sg, used,
                 rejected);
  }
  if (o.mask & kObsGradient) {  // (5.71)
    const int idx[2] = {red(kGradient), red(kGradientOffset)};
    const double h[2] = {1.0, -1.0};
    const double sg = o.sigma_alpha_rad > 0 ? o.sigma_alpha_rad : p.noise.gradient_rad;
    scalar_group(c, x, P, kObsGradient, idx, h, 2, o.alpha_rad - (x(kGradient) - x(kGradientOffset)), sg, used,
                 rejected);
  }
  mirror_upper(P);  // the Joseph updates kept the upper triangle only
}

// ---- propagation -----------------------------------------------------------------------------

// Forward step k-1 -> k over dt > 0. With a reference (at k-1) the prediction is linear about it.
void predict_forward(StateVector& x, Cov& P, double dt, const AbsoluteModelParams& p, const StateVector* ref,
                     Linearisation& L) {
  if (ref) {
    linearise(*ref, dt, p, L);
    x = L.fx + apply(L.M, deviation(x, *ref));  // f(ref) + Phi (x - ref)
  } else {
    linearise(x, dt, p, L);
    x = L.fx;
  }
  congruence(P, L.M);
  add_process_noise(P, L.G);
  symmetrise(P);  // (5.30)
}

// Backward step k+1 -> k (dt = t_{k+1} - t_k > 0): x_k = f^-1(x_{k+1}) (5.36), covariance with
// Phi := Phi^-1, Gamma := -Phi^-1 Gamma (5.34)-(5.35). ref = reference state at k.
void predict_backward(StateVector& x, Cov& P, double dt, const AbsoluteModelParams& p, const StateVector* ref,
                      Linearisation& L) {
  if (ref) {
    linearise(*ref, dt, p, L);
    const Sparse Mi = inverse_of(L.M);
    x = *ref + apply(Mi, deviation(x, L.fx));
  } else {
    // Newton on f(y) = x, starting from the first-order backward step.
    const StateVector target = x;
    linearise(target, dt, p, L, true);
    StateVector y = target - (L.fx - target);
    // One Newton step suffices: the first-order start is off by O(dt^2) in the rates, the step
    // leaves O(dt^4). The Jacobians for the covariance are those at the start point y0, which
    // differ from the ones at the solution by O(dt^2) relative (the unit tests check the
    // two-filter smoother against RTS).
    linearise(y, dt, p, L);
    y -= apply(inverse_of(L.M), L.fx - target);
    x = y;
  }
  add_process_noise(P, L.G);
  congruence(P, inverse_of(L.M));
  symmetrise(P);
}

// Sets the rows / columns of held states to zero.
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

// The masked sum used by the smoothers: held states get a unit diagonal so the factorisation exists.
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

double odometer_origin(std::span<const EpochObservations> e) {
  for (const auto& o : e)
    if ((o.mask & kObsOdometer) && std::isfinite(o.odometer_m)) return o.odometer_m;
  return 0.0;
}

// Asks the kernel for transparent huge pages on a large fresh buffer before it is first touched:
// with 4 KiB pages the first touch of the output columns (6 x 13 doubles per epoch, 340 MB for
// 3 h at 50 Hz) costs as much as the filtering itself. Only a hint; without it nothing changes.
void advise_huge_pages([[maybe_unused]] void* data, [[maybe_unused]] std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#endif
}

void allocate(Estimates& est, std::size_t n, bool with_sigma = true) {
  est.x.resize(N, static_cast<Eigen::Index>(n));  // not value-initialised: every column is written
  est.sigma.resize(N, with_sigma ? static_cast<Eigen::Index>(n) : 0);
  advise_huge_pages(est.x.data(), sizeof(double) * N * n);
  advise_huge_pages(est.sigma.data(), sizeof(double) * static_cast<std::size_t>(est.sigma.size()));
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

struct Runner {
  std::span<const EpochObservations> e;
  const AbsoluteModelParams& p;
  const SmootherOptions& opt;
  double l0;
  const StateVector* ref(std::size_t k) const { return opt.reference.size() == e.size() ? &opt.reference[k] : nullptr; }
};

// ---- backward filter with checkpoints ------------------------------------------------------------

// Epochs per block of recomputed backward predictions: 256 x (14 + 13 x 16 + 1) doubles = 450 KB
// (padded columns), which stays in the L2 cache between the recomputation and its use; the
// checkpoints cost 1.8 KB per block (4 MB for 3 h at 50 Hz).
constexpr std::size_t kBlock = 256;

// The backward filter's state at the top of one epoch's step (before the prediction to it).
struct BackwardCheckpoint {
  StateVector x;
  Cov P;
  GateState gate;
};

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

// The backward filter; stores its a-posteriori estimates and, when checkpoints is given, the
// state at the top of every block (block b covers epochs [b kBlock, min((b + 1) kBlock, n))).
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

// Recomputes the backward predictions of block b from its checkpoint, exactly as run_backward
// computed them (same operations from the same state); pred_x[k - b kBlock], pred_P[...].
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

}  // namespace
// ---- public ----------------------------------------------------------------------------------

const char* state_name(int i) {
  static const char* const names[N] = {"E_m",     "N_m",          "chainage_m", "speed_m_s", "azimuth_rad",
                                       "curvature_per_m", "cant_angle_rad", "cant_rate_rad_per_m",
                                       "odometer_scale", "gauge_m", "H_m", "gradient_rad", "gradient_offset_rad",
                                       "curvature_bias_per_m", "odometer_path_m"};
  return i >= 0 && i < N ? names[i] : "?";
}

double InnovationStats::rms() const { return std::sqrt(mean_d2_per_dof()); }

InnovationStats& InnovationStats::operator+=(const InnovationStats& o) {
  count += o.count;
  sum_z += o.sum_z;
  sum_d2_per_dof += o.sum_d2_per_dof;
  return *this;
}

std::size_t FilterStats::total_rejected() const {
  std::size_t s = 0;
  for (std::size_t r : rejected) s += r;
  return s;
}

StateSigma default_initial_sigma() {
  StateSigma s;
  s << 1.0, 1.0, 0.01, 0.5, 0.1, 0.01, 0.01, 0.001, 1e-3, 0.01, 1.0, 0.01, 0.005, 1e-3, 0.01;
  return s;
}

StateSigma default_diffuse_sigma() { return 1000.0 * default_initial_sigma(); }

StateSigma default_backward_ekf_sigma() {
  StateSigma s = default_diffuse_sigma();
  const StateSigma init = default_initial_sigma();
  for (int i : {static_cast<int>(kSpeed), static_cast<int>(kAzimuth), static_cast<int>(kCurvature),
                static_cast<int>(kCantRate), static_cast<int>(kOdometerScale)})
    s(i) = init(i);
  return s;
}

StateVector propagate(const StateVector& x, double dt_s) {
  Linearisation L;
  linearise(x, dt_s, AbsoluteModelParams{}, L);
  return L.fx;
}

StateVector initial_state_from_data(std::span<const EpochObservations> e, const AbsoluteModelParams& p, bool from_end) {
  StateVector x = StateVector::Zero();
  x(kOdometerScale) = p.odometer_scale;
  x(kGradientOffset) = p.gradient_offset_rad;
  const std::size_t n = e.size();
  if (n == 0) return x;
  auto at = [&](std::size_t i) -> const EpochObservations& { return from_end ? e[n - 1 - i] : e[i]; };
  const double t0 = at(0).t.seconds();
  const double l0 = odometer_origin(e);
  // Speed from the odometer: first reading and the first one >= 1 m away.
  double v = 0.0;
  std::size_t io = n;
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsOdometer) { io = i; break; }
  if (io < n) {
    for (std::size_t j = io + 1; j < n; ++j) {
      if (!(at(j).mask & kObsOdometer)) continue;
      const double dl = std::fabs(at(j).odometer_m - at(io).odometer_m);
      const double dts = std::fabs(at(j).t.seconds() - at(io).t.seconds());
      if (dl >= 1.0 && dts > 0) { v = dl / dts / p.odometer_scale; break; }
    }
    x(kChainage) = l0 + (at(io).odometer_m - l0) / p.odometer_scale;
    x(kOdometerPath) = at(io).odometer_m - l0;
  }
  // Position, height, azimuth.
  std::size_t ip = n;
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsPosition) { ip = i; break; }
  double tau = 0.0;
  if (ip < n) {
    for (std::size_t j = ip + 1; j < n; ++j) {
      if (!(at(j).mask & kObsPosition)) continue;
      double dE = at(j).E_m - at(ip).E_m, dN = at(j).N_m - at(ip).N_m;
      if (std::hypot(dE, dN) < 2.0) continue;
      if (from_end) dE = -dE, dN = -dN;
      tau = std::atan2(dE, dN);
      if (v == 0.0) v = std::hypot(dE, dN) / std::fabs(at(j).t.seconds() - at(ip).t.seconds());
      break;
    }
    // Back to the first (last) epoch along the azimuth.
    const double back = (at(ip).t.seconds() - t0) * v * (from_end ? -1.0 : 1.0);
    x(kEasting) = at(ip).E_m - back * std::sin(tau);
    x(kNorthing) = at(ip).N_m - back * std::cos(tau);
  }
  x(kSpeed) = v;
  x(kAzimuth) = tau;
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsHeight) { x(kHeight) = at(i).H_m; break; }
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsCant) { x(kCantAngle) = at(i).beta_rad; break; }
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsGauge) { x(kGauge) = at(i).gauge_m; break; }
  for (std::size_t i = 0; i < n; ++i)
    if (at(i).mask & kObsGradient) { x(kGradient) = at(i).alpha_rad + x(kGradientOffset); break; }
  return x;
}

SmootherResult forward_filter(std::span<const EpochObservations> e, const AbsoluteModelParams& p,
                              const SmootherOptions& opt) {
  SmootherResult res;
  if (!check_epochs(e, res)) return res;
  const std::size_t n = e.size();
  const Runner R{e, p, opt, odometer_origin(e)};
  allocate(res.forward, n);
  res.forward_used.assign(n, 0);
  res.forward_rejected.assign(n, 0);
  UpdateContext ctx{&p, &res.forward_stats, {}, R.l0};
  StateVector x = opt.initial_forward.size() == 1 ? opt.initial_forward[0] : initial_state_from_data(e, p, false);
  if (p.fix_odometer_scale) x(kOdometerScale) = p.odometer_scale;
  if (p.fix_gradient_offset) x(kGradientOffset) = p.gradient_offset_rad;
  Cov P = prior(p.initial_sigma, p);
  Linearisation L;
  for (std::size_t k = 0; k < n; ++k) {
    if (k > 0) {
      const double dt = (e[k].t - e[k - 1].t).seconds();
      if (dt > 0.0) predict_forward(x, P, dt, p, R.ref(k - 1), L);
      hold(P, p);
    }
    update_epoch(ctx, e[k], x, P, res.forward_used[k], res.forward_rejected[k]);
    hold(P, p);
    res.forward.x.col(static_cast<Eigen::Index>(k)) = x;
    write_sigma(P, res.forward.sigma.col(static_cast<Eigen::Index>(k)).data());
  }
  res.forward_stats.epochs = n;
  res.ok = true;
  return res;
}

namespace {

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
  d(kAzimuth) = wrap_pi(d(kAzimuth));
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

}  // namespace

SmootherResult smooth(std::span<const EpochObservations> e, const AbsoluteModelParams& p, const SmootherOptions& opt) {
  SmootherResult res;
  if (!check_epochs(e, res)) return res;
  const std::size_t n = e.size();
  const Runner R{e, p, opt, odometer_origin(e)};
  if (opt.keep_forward) allocate(res.forward, n);
  if (opt.keep_backward) allocate(res.backward, n);
  allocate(res.smoothed, n, opt.smoothed_sigma);
  if (opt.store_covariance) res.smoothed_covariance.resize(n);
  const bool rts = opt.kind == SmootherKind::Rts;

  // 1. Backward filter; for the two-filter combination it keeps a checkpoint per block.
  std::vector<BackwardCheckpoint> checkpoints;
  run_backward(R, res, rts ? nullptr : &checkpoints);

  // 2. Forward filter, combined on the fly with the backward prediction of each epoch, which is
  // recomputed one block at a time from the checkpoints.
  std::vector<StateVector> fx_post, fx_pred;
  std::vector<StateMatrix> fP_post, fP_pred;
  std::vector<Sparse> phi;
  if (rts) {
    fx_post.resize(n), fx_pred.resize(n), fP_post.resize(n), fP_pred.resize(n), phi.resize(n);
  }
  std::unique_ptr<StateVector[]> bx(rts ? nullptr : new StateVector[kBlock]);
  std::unique_ptr<Cov[]> bP(rts ? nullptr : new Cov[kBlock]);
  res.forward_used.assign(n, 0);
  res.forward_rejected.assign(n, 0);
  UpdateContext ctx{&p, &res.forward_stats, {}, R.l0};
  StateVector x = opt.initial_forward.size() == 1 ? opt.initial_forward[0] : initial_state_from_data(e, p, false);
  if (p.fix_odometer_scale) x(kOdometerScale) = p.odometer_scale;
  if (p.fix_gradient_offset) x(kGradientOffset) = p.gradient_offset_rad;
  Cov P = prior(p.initial_sigma, p);
  Linearisation L;
  for (std::size_t k = 0; k < n; ++k) {
    if (k > 0) {
      const double dt = (e[k].t - e[k - 1].t).seconds();
      if (dt > 0.0) {
        predict_forward(x, P, dt, p, R.ref(k - 1), L);
        if (rts) phi[k - 1] = L.M;
      } else if (rts) {
        phi[k - 1].n = 0;
      }
      hold(P, p);
    }
    if (rts) fx_pred[k] = x, fP_pred[k] = to_full(P);
    update_epoch(ctx, e[k], x, P, res.forward_used[k], res.forward_rejected[k]);
    hold(P, p);
    const auto kk = static_cast<Eigen::Index>(k);
    if (opt.keep_forward) {
      res.forward.x.col(kk) = x;
      write_sigma(P, res.forward.sigma.col(kk).data());
    }
    if (rts) {
      fx_post[k] = x, fP_post[k] = to_full(P);
      continue;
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
  }
  res.forward_stats.epochs = n;

  if (rts) {
    // Rauch-Tung-Striebel: G = P_k Phi^T (P_{k+1}^-)^-1.
    StateVector xs = fx_post[n - 1];
    StateMatrix Pss = fP_post[n - 1];
    res.smoothed.x.col(static_cast<Eigen::Index>(n - 1)) = xs;
    if (opt.smoothed_sigma) res.smoothed.sigma.col(static_cast<Eigen::Index>(n - 1)) = sigma_of(Pss);
    if (opt.store_covariance) res.smoothed_covariance[n - 1] = Pss;
    for (std::size_t k = n - 1; k-- > 0;) {
      StateMatrix Pp = fP_pred[k + 1];
      unmask(Pp, p);
      const Eigen::LLT<StateMatrix> llt(Pp);
      // Phi P_k (Phi = I + M), then G^T = Pp^-1 Phi P_k.
      StateMatrix PhiP = fP_post[k];
      for (int q = 0; q < phi[k].n; ++q)
        PhiP.row(kFull[phi[k].r[q]]) += phi[k].v[q] * fP_post[k].row(kFull[phi[k].c[q]]);
      const StateMatrix G = llt.solve(PhiP).transpose();
      StateVector d = xs - fx_pred[k + 1];
      d(kAzimuth) = wrap_pi(d(kAzimuth));
      xs = fx_post[k] + G * d;
      Pss = fP_post[k] + G * (Pss - fP_pred[k + 1]) * G.transpose();
      symmetrise(Pss);
      hold(Pss, p);
      res.smoothed.x.col(static_cast<Eigen::Index>(k)) = xs;
      if (opt.smoothed_sigma) res.smoothed.sigma.col(static_cast<Eigen::Index>(k)) = sigma_of(Pss);
      if (opt.store_covariance) res.smoothed_covariance[k] = Pss;
    }
  }
  compute_gaps(e, res);
  res.ok = true;
  return res;
}

}  // namespace trolley::estimation
