#pragma once
// Track alignment geometry: horizontal elements (lines, circular arcs, clothoids), stationing,
// vertical profile (grades with parabolic vertical arcs) and cant profile (linear ramps).
//
// Conventions (thesis 3.8, ARCHITECTURE.md): grid easting E, northing N, height H; azimuth
// measured from grid north, clockwise positive; curvature kappa = d(azimuth)/d(chainage), so
// right curves have positive curvature and positive radius. Cant is positive when the LEFT rail
// is higher (right curves), and is expressed in mm on the cant base (1500 mm standard gauge).
// Gradient is dH/ds (positive rising with chainage).
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace trolley::geometry {

/// One horizontal element. Radii are signed (right curve positive); 0 means infinite (straight).
struct HElement {
  enum Kind { Line, Arc, Clothoid } kind = Line;
  double length_m = 0;
  double radius_m = 0;        ///< Arc
  double radius_start_m = 0;  ///< Clothoid: radius at its start (0 = infinite)
  double radius_end_m = 0;    ///< Clothoid: radius at its end (0 = infinite)
};

/// A change of grade at `chainage_m` to `grade` (dH/ds after the change), rounded by a
/// parabolic vertical arc of radius `radius_m` (0 = sharp break) centred on the chainage.
struct GradeChange {
  double chainage_m = 0;
  double grade = 0;
  double radius_m = 0;
};

/// A cant profile point; cant varies linearly between points (ramps on transitions) and is
/// constant before the first and after the last point.
struct CantPoint {
  double chainage_m = 0;
  double cant_mm = 0;
};

/// How cant is applied: rotation about the track axis (Swiss practice, centre line height
/// unchanged) or by raising the outer rail (inner rail keeps the profile height).
enum class CantRotation { Axis, InnerRail };

struct AlignmentSpec {
  double start_chainage_m = 0;
  double start_E_m = 0, start_N_m = 0;
  double start_azimuth_rad = 0;
  std::vector<HElement> elements;
  double start_H_m = 0;
  double start_grade = 0;
  std::vector<GradeChange> grades;
  std::vector<CantPoint> cant;
  CantRotation cant_rotation = CantRotation::Axis;
  double gauge_mm = 1435.0;        ///< nominal gauge
  double cant_base_mm = 1500.0;    ///< base of the cant value (running circle distance)
  bool reference_rail_left = true; ///< rail the design height refers to for InnerRail (info)
};

/// A horizontal point of the alignment.
struct HPoint {
  double E_m = 0, N_m = 0;
  double azimuth_rad = 0;
  double curvature_per_m = 0;
};

/// Result of projecting a grid point onto the alignment (stationing).
struct Station {
  double chainage_m = 0;
  double offset_m = 0;   ///< perpendicular distance, positive to the RIGHT of the direction
};

/// ∫_0^T exp(i (a t + b t²)) dt as (real, imag), by a power series that is accurate to
/// double precision when |a T| + |b T²| <= 0.25 (callers split longer spans). Exposed for tests.
void heading_integral(double a, double b, double T, double& re, double& im);

/// An alignment built from a spec. Immutable, cheap to query (O(log n) element lookup).
class Alignment {
 public:
  /// Validates and builds; on error returns nullopt with `error` = "elements[i]: reason".
  static std::optional<Alignment> build(const AlignmentSpec& spec, std::string& error);

  const AlignmentSpec& spec() const { return spec_; }
  double start_chainage() const { return spec_.start_chainage_m; }
  double end_chainage() const { return starts_.back().s; }
  double length() const { return end_chainage() - start_chainage(); }

  /// Horizontal position, azimuth and curvature at chainage `s` (extrapolated along the
  /// tangent outside the alignment).
  HPoint point(double s) const;
  /// Curvature only (cheap: no position integration), 1/m, right curves positive.
  double curvature(double s) const;
  /// Design height of the track axis (profile), gradient dH/ds, vertical curvature d²H/ds².
  double height(double s) const;
  double gradient(double s) const;
  double vertical_curvature(double s) const;
  /// Design cant, mm (positive = left rail higher), and its rate d(cant)/ds, mm/m.
  double cant_mm(double s) const;
  double cant_rate_mm_per_m(double s) const;
  /// Index of the horizontal element containing `s` (clamped).
  size_t element_at(double s) const;

  /// Stationing: the chainage of the foot point of (E, N) and the signed offset (right +).
  /// `hint_s` (if given) starts the search near that chainage.
  Station station(double E_m, double N_m, std::optional<double> hint_s = std::nullopt) const;

 private:
  struct ElementStart {
    double s;          ///< chainage at the element start
    double E, N, az;   ///< point and azimuth at the start
    double k0, dk;     ///< curvature at the start, curvature change per m
  };
  static HPoint eval(const ElementStart& st, double u);
  AlignmentSpec spec_;
  std::vector<ElementStart> starts_;  ///< one per element + a sentinel at the end
};

}  // namespace trolley::geometry
