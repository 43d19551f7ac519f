#pragma once
// Polynomial FIR filters with derivatives, thesis 5.3.3, equations (5.5)-(5.17), and local
// polynomials on arbitrary (non-equidistant) abscissae.
//
// A polynomial of order p is fitted by least squares to the 2m+1 equidistant samples
// k = -m..m around sample i (5.6)-(5.7), x_{i+k} + v_k = b_0 + b_1 k + ... + b_p k^p, and only
// the coefficient needed is kept. Since the b_j are linear in the samples, every output is a
// convolution (5.5), (5.17):
//   value        y_i = b_0                     = sum_k alpha_k      x_{i+k}        (5.8)
//   1st deriv.   v_i = b_1 / dt                = sum_k alpha^v_k    x_{i+k} / dt   (5.11)
//   2nd deriv.   a_i = 2 b_2 / dt^2            = sum_k alpha^a_k    x_{i+k} / dt^2 (5.12)
// For m = 2, p = 3 these are (5.9), (5.13) and 2 x (5.14), with noise gains
// sum alpha_k^2 = 0.49 (5.10), 0.90 (5.15), 0.29 (5.16). (The thesis prints (5.10) as
// "sum alpha_k"; the variance propagation of a linear combination needs the squares, and only
// the squares give its 0.49.) Coefficients here are indexed by k = -m..m at position k + m and
// multiply x_{i+k} (symmetric for value and 2nd derivative, antisymmetric for the 1st).
//
// Edges: the thesis discards the first and last m outputs (5.3.3, "PrePreFilter"). EdgeMode::Shift
// (default) instead evaluates the polynomial of the first / last full window at the edge sample
// (k != 0): same order and smoothing window, larger noise gain (poly_fir_noise_gain tells how
// much), still unbiased for polynomials up to order p. EdgeMode::Discard gives NaN there.
//
// Missing / labelled samples: where the window of sample i contains samples marked invalid (a
// MAD blunder label or NaN), sample i is computed by the same least-squares fit over the valid
// samples of its window only (not a convolution any more; still exact for polynomials of order
// <= p); with fewer than p + 2 valid samples the output is NaN.
//
// Local polynomials (local_poly): the same least-squares fit on arbitrary abscissae u (time in
// seconds, chainage in metres). Abscissae are centred on the evaluation point and scaled by the
// window's half-span before the Vandermonde normal equations are formed, which keeps them well
// conditioned for the orders used here (<= 5); this is the thesis's (5.3.4) remedy for the ill
// conditioned Vandermonde system. Pass abscissae relative to a nearby origin (e.g. seconds since
// the first epoch, see seconds_since) so that double keeps ns resolution.
#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <vector>

#include "timing/time.hpp"

namespace trolley::filters {

/// Highest polynomial order supported by every function here (normal equations up to 8 x 8).
inline constexpr int kMaxPolyOrder = 7;

/// Which output of the fitted polynomial: value (b_0), first derivative d/du, second d²/du².
enum class Derivative : int { Value = 0, First = 1, Second = 2 };

enum class EdgeMode : uint8_t {
  Shift,    ///< edge samples from the first / last full window, evaluated off-centre (default)
  Discard,  ///< NaN for the first and last half_width samples, as the thesis's PrePreFilter
};

/// Filter design: 2 * half_width + 1 base points, polynomial order (order < 2 * half_width + 1,
/// order <= kMaxPolyOrder), derivative (<= order).
struct PolyFirSpec {
  int half_width = 2;  ///< m: window k = -m..m
  int order = 3;       ///< p
  Derivative derivative = Derivative::Value;
  [[nodiscard]] bool valid() const;
};

/// Convolution coefficients alpha_k, k = -m..m (index k + m), of the fitted polynomial's value /
/// derivative evaluated at offset `at` (in sample units, -m <= at <= m; 0 = the centred filter).
/// Derivatives are per sample interval (multiply by 1/dt^d for physical units), and include the
/// d! factor, so First gives b_1 and Second gives 2 b_2. Empty vector for an invalid spec.
[[nodiscard]] Eigen::VectorXd poly_fir_coefficients(const PolyFirSpec& spec, int at = 0);

/// Noise gain sum alpha_k^2 (per sample interval, i.e. before the 1/dt^{2d} factor): the
/// variance of the output relative to the variance of one white-noise input sample.
[[nodiscard]] double poly_fir_noise_gain(const Eigen::VectorXd& coefficients);

/// Applies the filter to an equidistant series x with sample interval dt (unit of the abscissa,
/// e.g. seconds: the result of a derivative is per dt^d). `valid` (optional, same length, nonzero
/// = usable) marks labelled samples to leave out; NaN samples are always left out. Edges per
/// `edges`. One output per input sample.
[[nodiscard]] Eigen::VectorXd poly_fir_apply(const Eigen::VectorXd& x, double dt, const PolyFirSpec& spec,
                                             EdgeMode edges = EdgeMode::Shift,
                                             std::span<const uint8_t> valid = {});

/// Least-squares polynomial of order `order` through the samples (u_j, x_j), j in [first, last]
/// (inclusive indices), evaluated at u0: value or derivative d/du at u0. Samples with NaN x or
/// with valid[j] == 0 (when `valid` is given) are left out. Returns NaN with fewer than
/// order + 1 usable samples or when all abscissae coincide.
[[nodiscard]] double local_poly_eval(std::span<const double> u, std::span<const double> x, std::size_t first,
                                     std::size_t last, double u0, int order, Derivative derivative,
                                     std::span<const uint8_t> valid = {});

/// Local polynomial filter on non-equidistant abscissae (e.g. chainage): for every sample i the
/// polynomial of `order` is fitted to the samples within |u_j - u_i| <= half_window (same unit as
/// u) and evaluated at u_i. u must be non-decreasing. NaN where fewer than order + 2 samples.
[[nodiscard]] Eigen::VectorXd local_poly_filter(const Eigen::VectorXd& u, const Eigen::VectorXd& x,
                                                double half_window, int order, Derivative derivative,
                                                std::span<const uint8_t> valid = {});

/// local_poly_filter on every stride-th sample, linearly interpolated (by index) to all samples;
/// the plain filter when stride <= 1 or there are fewer than 2 stride samples. For windows of
/// many metres over 50 Hz samples the full filter costs O(n * window) per call (hours of a long
/// run); a stride of 0.2 s keeps > 100 samples in a 20 m window.
[[nodiscard]] Eigen::VectorXd local_poly_filter_strided(const Eigen::VectorXd& u, const Eigen::VectorXd& x,
                                                        double half_window, int order, Derivative derivative,
                                                        Eigen::Index stride);

/// Seconds from t0 to each t (exact integer ns difference, then converted): abscissae for the
/// functions above.
[[nodiscard]] Eigen::VectorXd seconds_since(std::span<const GpsTime> t, GpsTime t0);

}  // namespace trolley::filters
