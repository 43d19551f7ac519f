#pragma once
// The absolute model: the thesis's 13-state extended Kalman filter of the trolley's motion on the
// track plus two states of our own (the wheels' curvature bias, the odometer path), with forward
// filter, backward filter and smoothers; thesis 5.4.1-5.4.3, equations (5.23)-(5.78).
//
// State (5.43), units SI, frames as in processing/models/reduction.hpp:
//   0 E (Y)   easting of the track centre line, m        7 n'  change of beta per chainage, rad/m
//   1 N (X)   northing of the track centre line, m       8 mu  odometer scale, 1
//   2 l       chainage (true path length), m             9 s   track gauge, m
//   3 v       tangential speed along tau, m/s           10 H   height of the centre line, m
//   4 tau     azimuth of motion (north, clockwise), rad 11 alpha gradient, rad (uphill positive)
//   5 kappa   curvature, 1/m (positive = right turn)    12 alpha0 gradient sensor zero offset, rad
//   6 beta    transversal inclination, rad (positive right-down; cant = base * sin beta)
//  13 b_kappa bias of the wheel curvature observation, 1/m (not in the thesis, see below)
//  14 o       odometer path since the pass's first odometer reading, m (not in the thesis, below)
// State transition (5.44)-(5.57) (a circle with uniform speed in plan, a straight inclined line in
// elevation), its Jacobian (5.58)-(5.64), observations (5.65)-(5.71):
//   E, N, H of the centre line (GPS after (5.19)); l_odo = l_0 + o (see below); beta; s;
//   alpha_incl = alpha - alpha0; o' = mu v.
// The odometer: (5.67) reads l_odo = l_0 + mu (l - l_0), i.e. mu scales the whole path since l_0.
// With mu walking (nu), a change of mu there rescales every metre already rolled: 5 km into
// long-gps, mu's walk over a 60 s bridge moved the predicted odometer by metres, and the bridged
// along-track position was 0.4 m (smoother) / 10 m (forward filter) off. Here the odometer path o
// is a state that integrates the current scale, o' = mu v, and the odometer observes it directly;
// for a constant mu the two models are the same (o = mu (l - l_0)).
// Process noise (5.75)-(5.78): w = (a_t, dkappa, o, nu, zeta, kappa_v, eta) through Gamma. The
// printed Gamma (5.78) is garbled in the source text (14 x 8); the one used here is re-derived from
// the same higher-order expansion (2.16): columns
//   a_t:     E,N += 1/2 dt^2 (sin tau, cos tau), l += 1/2 dt^2, v += dt, tau += 1/2 kappa dt^2,
//            H += 1/2 sin(alpha) dt^2, o += 1/2 mu dt^2
//   dkappa:  E,N += 1/6 v^3 dt^3 (cos tau, -sin tau), tau += 1/2 v^2 dt^2, kappa += v dt
//   o:       beta += 1/2 v^2 dt^2, n' += v dt
//   nu:      mu += v dt, o += 1/2 v^2 dt^2;  zeta: s += v dt;  eta: alpha0 += v dt
//   kappa_v: H += 1/2 v^2 cos(alpha) dt^2, alpha += v dt
//   b_kappa: a random walk in path length, variance sigma^2 |v dt| per epoch (not scaled, below)
// The wheel curvature (kObsCurvature) observes kappa + b_kappa: the two measuring wheels give the
// plan's shape without GPS noise, but their radii change with dirt (a relative change eps of one
// wheel reads as eps / gauge of curvature), so their bias wanders with the path. As a state, GPS
// fixes the bias over the long run and the wheels the shape over tens of metres; a wrong fix that
// bends the plan by 35 mm over 20 m would need the bias to jump by 5e-4 /m, 15 sigma of its walk.
// The state is unobserved (its variance only grows) when no curvature observation comes.
// Q is per epoch as in the thesis, scaled by reference_interval_s / dt when reference_interval_s >
// 0 (default 1 s, the thesis's 1 Hz GPS rate): the tuning of Table 6-3 then gives the same
// variance growth per second at any epoch rate (0 = exactly the thesis's per-epoch Q).
//
// Updates: the measurement update is the Joseph form (5.29), evaluated factor by factor, followed by
// the symmetrisation (5.30)-(5.31). Observations are processed one scalar at a time; the position
// block with its full 3 x 3 covariance (5.74) is decorrelated by the Cholesky factor of R first
// (exactly equivalent to the joint update). Innovation gating: the squared Mahalanobis distance
// nu^T S^-1 nu of each observation group (the position block jointly) against a chi-square
// threshold; rejections are counted; after `reset_after` consecutive rejections of one group the
// next one is accepted (counted as forced) so that a filter cannot lock itself out after a jump.
//
// Backward filter (5.32)-(5.40): the same model run backwards in time with Phi := Phi^-1 and
// Gamma := -Phi^-1 Gamma (5.34)-(5.35); the backward state propagation inverts the forward one
// (5.36) by Newton iteration on f (Phi is unit triangular up to ordering, Phi^-1 = I - M + M^2),
// rather than with the linear extrapolation (5.40). It starts from a diffuse prior (`diffuse`) so
// that the prior is not counted twice (as an EKF, without a reference, a weak prior on the
// nonlinear states; see default_backward_ekf_sigma). Two-filter smoother (5.41)-(5.42): the thesis combines the
// two a-posteriori estimates, which counts the observation of epoch k twice; here the forward
// a-posteriori estimate is combined with the backward PREDICTION at k (all data after k), which is
// the exact fixed-interval smoother for a linear model, evaluated in the equivalent form
//   x = x_f + P_f (P_f + P_b)^-1 (x_b - x_f),  P = P_f - P_f (P_f + P_b)^-1 P_f.
// RTS smoother (Rauch-Tung-Striebel) on the same model, for comparison: both agree to rounding for
// a linear model (use `reference` below to make the model exactly linear).
//
// Linearisation: by default the EKF relinearises at its current estimate. With a `reference`
// trajectory (one state per epoch, e.g. a previous smoothed solution) every Jacobian and every
// nonlinear prediction is evaluated at the reference, i.e. a linearised Kalman filter: exactly
// linear, so forward, backward and smoothers are mutually consistent; a second pass linearised
// about the first smoothed solution also removes most of the EKF's linearisation error.
//
// Holding parameters (5.4.3): `fix_odometer_scale` / `fix_gradient_offset` keep mu / alpha0 at the
// given values with zero variance (rows and columns of P stay zero; their sigma reads 0).
//
// Performance: the gauge is carried as a scalar beside a dense 14 x 14 covariance of the other
// states (it is structurally uncoupled, see detail/kernels.hpp), the fixed sparsity of Phi and
// Gamma is exploited, no allocation per epoch (outputs are allocated once up front). The
// two-filter smoother does not store the backward predictions: it keeps a checkpoint of the
// backward filter every 256 epochs and recomputes one block of predictions at a time (identical
// numbers; costs a second backward pass, saves 120 + 15 doubles per epoch). The kernels use FMA
// (AVX2 / AVX-512 clones chosen at load time), reordered sums, upper-triangle Joseph updates and
// an L D L^T combination: results equal a plain dense 15 x 15 evaluation of the same equations to
// rounding, not bit for bit (test FiltersAndSmootherMatchDenseReference: forward within 1e-9, the
// diffusely started backward filter and the smoother within 1e-6 of sigma).
#include <Eigen/Core>

#include <bit>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "timing/time.hpp"

namespace trolley::estimation {

inline constexpr int kStateCount = 15;
using StateVector = Eigen::Matrix<double, kStateCount, 1>;
using StateMatrix = Eigen::Matrix<double, kStateCount, kStateCount>;
/// One column per epoch, one row per state: row(kGauge) is the gauge column over time.
using StateColumns = Eigen::Matrix<double, kStateCount, Eigen::Dynamic>;

/// Indices into the state vector (5.43).
enum State : int {
  kEasting = 0,         ///< Y, m
  kNorthing = 1,        ///< X, m
  kChainage = 2,        ///< l, m
  kSpeed = 3,           ///< v, m/s
  kAzimuth = 4,         ///< tau, rad
  kCurvature = 5,       ///< kappa, 1/m
  kCantAngle = 6,       ///< beta, rad
  kCantRate = 7,        ///< n' = d beta / dl, rad/m (twist per metre = base * n')
  kOdometerScale = 8,   ///< mu, 1
  kGauge = 9,           ///< s, m
  kHeight = 10,         ///< H, m
  kGradient = 11,       ///< alpha, rad
  kGradientOffset = 12, ///< alpha0, rad
  kCurvatureBias = 13,  ///< b_kappa, 1/m: wheel curvature minus track curvature (kObsCurvature)
  kOdometerPath = 14,   ///< o, m: what the odometer has rolled since its first reading (integral of mu dl)
};

/// Short column names of the states, in order (for products and diagnostics).
[[nodiscard]] const char* state_name(int index);

/// Observation groups of one epoch (bit mask).
enum ObservationBits : uint8_t {
  kObsPosition = 1 << 0,   ///< E, N of the centre line (covariance var_E, var_N, cov_EN)
  kObsHeight = 1 << 1,     ///< H of the centre line (var_H; cov_EH, cov_NH when with position)
  kObsOdometer = 1 << 2,   ///< odometer path l_odo (5.67), as l_0 + o
  kObsCant = 1 << 3,       ///< beta from the cross inclinometer (5.68)
  kObsGauge = 1 << 4,      ///< track gauge (5.69)
  kObsGradient = 1 << 5,   ///< alpha reading of the long inclinometer (5.71)
  /// kappa + b_kappa from the two measuring wheels (d(l_left - l_right)/dl / gauge): not in the
  /// thesis's model; the plan shape without GPS noise, which a wrong RTK fix contradicts.
  kObsCurvature = 1 << 6,
};
inline constexpr int kObservationGroups = 7;
/// Index of an observation group in FilterStats' arrays: the bit's position.
[[nodiscard]] constexpr int group_index(ObservationBits bit) { return std::countr_zero(static_cast<unsigned>(bit)); }

/// Everything observed at one filter epoch (synchronised, reduced, corrected). Fields whose bit
/// is not set in `mask` are ignored. A sigma of 0 means the default of MeasurementNoise.
struct EpochObservations {
  GpsTime t;
  uint8_t mask = 0;
  double E_m = 0, N_m = 0, H_m = 0;
  double var_E_m2 = 0, var_N_m2 = 0, var_H_m2 = 0;     ///< from models::gps_sigma (squared)
  double cov_EN_m2 = 0, cov_EH_m2 = 0, cov_NH_m2 = 0;  ///< (5.74) off-diagonals
  double odometer_m = 0;
  double beta_rad = 0;
  double gauge_m = 0;
  double alpha_rad = 0;
  double kappa_per_m = 0;  ///< wheel curvature in the direction of motion, bias included (kObsCurvature)
  double sigma_odometer_m = 0, sigma_beta_rad = 0, sigma_gauge_m = 0, sigma_alpha_rad = 0, sigma_kappa_per_m = 0;
};

/// Table 6-2 (non-GPS rows). GPS sigmas come with each epoch (models::gps_sigma).
struct MeasurementNoise {
  double odometer_m = 0.010;
  double beta_rad = 1.0e-3;
  double gauge_m = 0.5e-3;
  double gradient_rad = 5.0e-3;
  /// Wheel curvature (kObsCurvature), per observation at the pipeline's 50 Hz: the wheels' slope
  /// over +-2 m after bias removal is within ~5e-5 /m of the truth (short-gps), but neighbouring
  /// epochs share their windows; 2e-4 at 50 Hz weighs them about as one 3e-5 reading per second
  /// (tools/bench/accuracy: across-track 3.0 mm against 3.4 / 4.7 mm with 3e-4 / 1e-4).
  double curvature_per_m = 2.0e-4;
};

/// Table 6-3: standard deviations of the disturbance vector w (5.75) per reference interval.
struct ProcessNoise {
  /// a_t. Table 6-3 has 0.01 m/s^2; here 0.1: the operator starts and stops at up to 0.2 m/s^2
  /// (thesis 4.4.5), and with 0.01 the speed state cannot follow -- the 50 Hz odometer readings
  /// then fail the gate one after another (a backward filter starting at a stop lost the
  /// odometer on long-gps) and the forward filter lags (across-track 78 mm against 19 mm with
  /// 0.1 on short-gps; smoothed cant 0.145 against 0.103 mm: tools/bench/accuracy).
  double tangential_accel_m_s2 = 0.1;
  double curvature_rate_per_m2 = 0.001;      ///< dkappa (5.77), modified normal jerk
  double cant_second_derivative_rad_m2 = 1e-4;  ///< o
  /// nu. Table 6-3 has 1e-3 (per reference interval: 1.2e-3 per sqrt(s) at walking speed); here
  /// 1e-4, still ten times what wheel dirt does (about 1e-5 per sqrt(m)). With 1e-3 a 60 s outage
  /// 1.8 km into a run is bridged by the smoother to 6 mm along-track but with a sigma of 58 mm,
  /// and the forward filter drifts by 0.12 m (1e-4: 10 mm, sigma 13 mm, forward 13 mm; test
  /// OdometerBridgesAnOutageFarFromTheStart); with
  /// the thesis's (5.67) instead of the odometer path state it also moved the smoothed chainage
  /// by decimetres (long-gps). See tools/bench/accuracy, along-track.
  double odometer_scale_rate_per_m = 1e-4;
  double gauge_rate_m_per_m = 0.001;         ///< zeta
  double vertical_curvature_per_m = 0.001;   ///< kappa_v
  /// eta. Table 6-3 has 1e-4; here 1e-5: with 1e-4 the zero offset may walk 1e-3 rad in a minute
  /// at walking speed, and the smoother then lets the height follow the receiver's correlated
  /// vertical error (60 s, 8 mm) instead of the long inclinometer's shape. A heated sensor box
  /// drifts by about 5e-6 rad per deg C while warming up and little after; 1e-5 still follows
  /// that (tools/bench/accuracy, 8 seeds: height 7.2 mm RMS against 8.5 mm with 1e-4).
  double gradient_offset_rate_rad_m = 1e-5;
  /// Random walk of the wheel curvature bias b_kappa, 1/m per sqrt(m) of path (not per reference
  /// interval: dirt builds up with the distance rolled, not with time). Two wheels whose radii
  /// each walk by 1e-5 per sqrt(m) (tools/trolley-sim's default dirt_noise) on a 1.435 m gauge
  /// give sqrt(2) 1e-5 / 1.435 = 1e-5 /m per sqrt(m).
  double curvature_bias_per_m_sqrt_m = 1e-5;
};

/// Innovation gating. Thresholds are chi-square quantiles at p = 0.999 for 1, 2, 3 degrees of
/// freedom: a correct observation is rejected once in 1000.
struct Gating {
  bool enabled = true;
  double chi2_1dof = 10.828;
  double chi2_2dof = 13.816;
  double chi2_3dof = 16.266;
  int reset_after = 10;  ///< consecutive rejections of a group before one is forced in (0 = never)
};

/// Standard deviations of a prior, per state.
using StateSigma = StateVector;

/// Default a-priori sigma of the forward filter's first state (set from the first observations):
/// E,N,H 1 m, l 0.01 m, v 0.5 m/s, tau 0.1 rad, kappa 0.01 1/m, beta 0.01 rad, n' 0.001 rad/m,
/// mu 1e-3, s 0.01 m, alpha 0.01 rad, alpha0 0.005 rad, b_kappa 1e-3 1/m (wheel radii calibrated
/// to 1e-3 relative read as up to 1e-3 / 1.435 /m of curvature), o 0.01 m.
[[nodiscard]] StateSigma default_initial_sigma();
/// Default diffuse prior of the backward filter when it is linearised about a reference (then it
/// is a linear filter): 1000 x the initial sigma. The prior's information leaks into the smoother
/// as about (sigma_smoothed / sigma_diffuse)^2 x (prior offset), i.e. < 1e-5 sigma here; larger
/// values start to cost digits in the first backward updates.
[[nodiscard]] StateSigma default_diffuse_sigma();
/// Default prior of the backward filter as an EKF (no reference): diffuse in the states that
/// enter the model linearly, the initial sigma in speed, azimuth, curvature, cant rate and
/// odometer scale. Those five enter through sin, cos and products (v sin tau, v^2 kappa, n' v,
/// mu v): diffuse, the first fixes of a backward start at standstill (where tau and kappa are not
/// observable) throw the EKF onto a wrong branch -- curvature 50 /m, then kilometres off once the
/// trolley moves -- and with (5.67)'s mu (l - l0) at the end of a 10 km pass, mu and l both
/// diffuse linearised 10 m wrong (long-gps did both).
/// The two-filter combination counts this prior twice: against a start diffuse in all but v and
/// mu the smoothed states move by 0.05 sigma in the last seconds of a run and 0.04 sigma 10 s
/// before its end (test RtsAndTwoFilterSmootherAgreeOnLinearisedModel). A pass linearised about a
/// reference (the pipeline's last iteration) starts diffuse and is exact.
[[nodiscard]] StateSigma default_backward_ekf_sigma();

struct AbsoluteModelParams {
  MeasurementNoise noise;
  ProcessNoise process;
  Gating gating;
  double reference_interval_s = 1.0;  ///< Q scaling interval, see above (0 = per epoch)
  bool fix_odometer_scale = false;    ///< hold mu (5.4.3)
  double odometer_scale = 1.0;        ///< its value when held, and the initial value otherwise
  bool fix_gradient_offset = false;   ///< hold alpha0 (5.4.3)
  double gradient_offset_rad = 0.0;   ///< its value when held, and the initial value otherwise
  StateSigma initial_sigma = default_initial_sigma();
  StateSigma diffuse_sigma = default_diffuse_sigma();            ///< backward start, with a reference
  StateSigma backward_ekf_sigma = default_backward_ekf_sigma();  ///< backward start, as an EKF
};

/// Options of forward_filter and smooth (the two-filter smoother (5.41)-(5.42); the RTS smoother
/// it is tested against lives in tests/unit/estimation/rts_reference.hpp).
struct SmootherOptions {
  /// Linearise about this trajectory (one state per epoch) instead of the running estimate.
  std::span<const StateVector> reference = {};
  /// Initial state of the forward filter (and linearisation point of the backward filter's start);
  /// empty = initial_state_from_data.
  std::span<const StateVector> initial_forward = {};
  std::span<const StateVector> initial_backward = {};
  bool store_covariance = false;  ///< also keep the full smoothed covariance per epoch
  /// smooth() only: also return the forward / backward filter's estimates (SmootherResult::forward,
  /// ::backward; 2 x kStateCount doubles per epoch each, 240 MB apiece for 3 h at 50 Hz). When false that
  /// member stays empty (0 columns); the smoothed estimates and all counts are the same.
  bool keep_forward = true;
  bool keep_backward = true;
  /// smooth() only: compute the smoothed sigma (SmootherResult::smoothed.sigma). When false that
  /// member stays empty (0 columns) and the two-filter combination skips W = L^-1 P_f, the
  /// triangular solve with kStateCount - 1 right-hand sides that only the sigma needs, and the
  /// output's kStateCount doubles per epoch; the smoothed x is the same bit for bit (it never uses W). For callers
  /// that need only the smoothed states, e.g. the wrong-fix detection smoothings. store_covariance
  /// still computes W (the covariance is kept, only the sigma is not written).
  bool smoothed_sigma = true;
};

/// Estimates of one filter over all epochs.
struct Estimates {
  StateColumns x;      ///< state per epoch
  StateColumns sigma;  ///< sqrt of the covariance diagonal per epoch
};

/// Innovation statistics of one observation group over the ACCEPTED observations (used or forced,
/// not gated out), for the "residual statistics" of a summary. Sums, so that passes add up
/// (operator+=); the means are computed on demand.
///   Scalar groups (odometer, cant, gauge, gradient; height without a position): the normalised
///   innovation z = nu / sqrt(S), S = h P h^T + r the innovation variance at the update.
///   Position group (E, N and H when present, decorrelated jointly with (5.74)): the squared
///   Mahalanobis distance d2 = nu^T S^-1 nu of the block divided by its degrees of freedom m
///   (2 or 3); a scalar group contributes d2 / 1 = z^2 there as well.
/// With a consistent filter E[z] = 0 and E[d2 / m] = 1: rms() near 1 says the noise model fits,
/// clearly above 1 that R or Q is too small (or blunders got in), below 1 too large.
struct InnovationStats {
  std::size_t count = 0;       ///< accepted observations (position group: accepted blocks)
  double sum_z = 0.0;          ///< sum of z = nu / sqrt(S); scalar groups only (0 for position)
  double sum_d2_per_dof = 0.0; ///< sum of d2 / m (= z^2 for a scalar group)
  /// Mean normalised innovation, dimensionless (a bias shows here); 0 for the position group.
  [[nodiscard]] double mean_z() const { return count ? sum_z / static_cast<double>(count) : 0.0; }
  /// Mean d2 / m, dimensionless, expected 1 (the position group's figure).
  [[nodiscard]] double mean_d2_per_dof() const { return count ? sum_d2_per_dof / static_cast<double>(count) : 0.0; }
  /// RMS of the normalised innovation, sqrt(mean d2 / m), dimensionless, expected 1.
  [[nodiscard]] double rms() const;
  InnovationStats& operator+=(const InnovationStats& o);
};

/// Counts per observation group (index = bit position of ObservationBits).
struct FilterStats {
  std::size_t epochs = 0;
  std::size_t used[kObservationGroups] = {};
  std::size_t rejected[kObservationGroups] = {};  ///< gated out
  std::size_t forced[kObservationGroups] = {};    ///< accepted by the reset rule despite the gate
  /// Innovation statistics per group (same index). A height observed together with the position
  /// is part of the position block's d2 and does not appear in innovation[bit of kObsHeight].
  InnovationStats innovation[kObservationGroups] = {};
  [[nodiscard]] std::size_t total_rejected() const;
};

struct SmootherResult {
  bool ok = false;
  std::string error;                 ///< why not ok (unsorted epochs, no data, ...)
  Estimates forward, backward, smoothed;  ///< forward / backward empty unless kept (SmootherOptions)
  FilterStats forward_stats, backward_stats;
  std::vector<uint8_t> forward_used, forward_rejected;    ///< ObservationBits per epoch
  std::vector<uint8_t> backward_used, backward_rejected;
  /// Seconds to the nearest epoch whose position was accepted by the forward or backward filter
  /// (0 at an epoch with an accepted fix): > 0 marks GPS outages and float stretches bridged by
  /// the odometer and the inclinations. Infinity when no fix was accepted at all.
  Eigen::VectorXd position_gap_s;
  /// Epochs at which the two-filter combination failed (P_f + P_b not positive definite, which a
  /// consistent filter never produces): the forward estimate stands there. Expected 0.
  std::size_t combination_failures = 0;
  std::vector<StateMatrix> smoothed_covariance;  ///< when store_covariance
};

/// A starting state from the first (from_end = false) or last observations: position and height
/// of the first fix, azimuth from the first fix at least 2 m away, speed from the odometer, the
/// first cant, gauge and gradient readings, mu and alpha0 from params, kappa = n' = 0.
[[nodiscard]] StateVector initial_state_from_data(std::span<const EpochObservations> epochs,
                                                  const AbsoluteModelParams& params, bool from_end = false);

/// Forward filter only (5.29)-(5.31), (5.44)-(5.78).
[[nodiscard]] SmootherResult forward_filter(std::span<const EpochObservations> epochs, const AbsoluteModelParams& params,
                                            const SmootherOptions& options = {});

/// Forward filter, backward filter and two-filter smoother. Epochs must have non-decreasing times.
[[nodiscard]] SmootherResult smooth(std::span<const EpochObservations> epochs, const AbsoluteModelParams& params,
                                    const SmootherOptions& options = {});

/// The state transition f (5.45)-(5.57) over dt seconds (negative dt runs the model backwards to
/// first order), for tests and for callers that need to propagate a state.
[[nodiscard]] StateVector propagate(const StateVector& x, double dt_s);

}  // namespace trolley::estimation
