#pragma once
// Internal to trolley::estimation (and its tests): the absolute model's reduced covariance and
// the sparse Phi - I and Gamma it is propagated with, and the covariance kernels on them.
//
// Performance (issue 7): the gauge s (state 9) is structurally uncoupled: Phi (5.58) has no entry
// in its row or column, Gamma's zeta column touches only it, its observation (5.69) only it. Its
// covariance row and column therefore stay exactly zero off the diagonal, and the filters carry
// it as a scalar next to a dense NR x NR = 14 x 14 covariance of the other states (Cov), stored
// column-major with a column stride of NS = 16 doubles (whole AVX2 / AVX-512 vectors; the 2
// padding rows are zero). Every operation on the 14 x 14 block is the one on the full
// kStateCount x kStateCount matrix with the zero terms left out; since session 3 the kernels
// contract products into FMAs, reorder sums and evaluate the Joseph update on the upper triangle
// only, so the numbers equal the plain evaluation to rounding (test
// FiltersAndSmootherMatchDenseReference compares with a dense Eigen reference).
#include <cassert>
#include <limits>

#include "processing/estimation/absolute_model.hpp"

namespace trolley::estimation::detail {

constexpr int N = kStateCount;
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

constexpr int NR = N - 1;  // coupled states: all but the gauge (reduced indices 0..13)
// Column stride of the reduced covariance: NR = 14 rounded up to whole 4-double (AVX2) vectors. The
// padding rows 14..15 are zero and stay zero (every kernel adds multiples of zero to them).
constexpr int NS = 16;
// Reduced index of each full state (-1: the gauge) and back.
static_assert(N == 15, "kRed and kFull list the 15 states of absolute_model.hpp");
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

/// The reduced covariance as the full kStateCount x kStateCount matrix.
StateMatrix to_full(const Cov& P);

// Phi - I as a short list of (row, col, value) in reduced indices: kMEntries = 15 for (5.58) with
// the odometer path, kSquare.n more for Phi^-1.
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
// The pattern of Phi^-1 - I: the kMEntries entries of M, then the kSquare entries of M^2 (inverse_of).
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

// ---- covariance kernels (kernels.cpp) -------------------------------------------------------------
// The hot ones are TROLLEY_HOT (target_clones) at their definitions only: a caller in another
// translation unit calls the plain symbol, the load-time resolver the defining unit emits.

/// P := (I + M) P (I + M)^T for M = Phi - I (linearise) or Phi^-1 - I (inverse_of).
void congruence(Cov& P, const Sparse& M);
/// P += Gamma Q Gamma^T (Q diagonal (5.76)).
void add_process_noise(Cov& P, const SparseGamma& G);
/// (5.30)-(5.31): P := (P + P^T) / 2, in place.
void symmetrise(Cov& P);
void symmetrise(StateMatrix& P);
/// (I + M)^-1 - I = -M + M^2 (M is nilpotent with M^3 = 0 for (5.58)); M as linearise writes it.
Sparse inverse_of(const Sparse& M);
/// a - b with the azimuth difference taken to [-pi, pi) (numeric::wrap_pi_fmod): states on
/// different branches of the azimuth (a backward start from atan2 at -3.1 rad, a reference that
/// ran on to +3.2 rad) are 0.08 rad apart, not 2 pi. Every deviation from a linearisation
/// reference goes through here.
StateVector deviation(const StateVector& a, const StateVector& b);
/// (I + M) d.
StateVector apply(const Sparse& M, const StateVector& d);

// Within the measurement update of one epoch only the upper triangle of the 14 x 14 block is kept
// current (Joseph updates write it, everything in between reads it through `upper`); the lower
// triangle is restored by mirror_upper at the end of the epoch's update, before anything reads
// whole rows or columns again.
inline double upper(const Cov& P, int i, int j) { return i <= j ? P(i, j) : P(j, i); }
/// Restores the lower triangle from the upper one (after the Joseph updates of an epoch).
void mirror_upper(Cov& P);
/// Joseph form (5.29) for one scalar observation with sparse row h (nh entries at the reduced
/// indices idx), innovation innov, variance r and innovation variance s; upper triangle only.
void joseph_scalar(StateVector& x, Cov& P, const int* idx, const double* h, int nh, double innov, double r,
                               double s);
/// The same for the gauge observation (5.69), h = 1 on the gauge alone: only the scalar changes.
void joseph_gauge(StateVector& x, Cov& P, double innov, double r, double s);

/// Sets the rows / columns of held states (fix_odometer_scale, fix_gradient_offset) to zero.
void hold(Cov& P, const AbsoluteModelParams& p);
void hold(StateMatrix& P, const AbsoluteModelParams& p);
/// The diagonal prior of sigma s, held states zero.
Cov prior(const StateSigma& s, const AbsoluteModelParams& p);
/// The masked sum used by the smoothers: held states get a unit diagonal so the factorisation exists.
void unmask(StateMatrix& A, const AbsoluteModelParams& p);
/// sqrt of the diagonal in full order into out[0, kStateCount).
void write_sigma(const Cov& P, double* __restrict out);
StateVector sigma_of(const StateMatrix& P);

}  // namespace trolley::estimation::detail
