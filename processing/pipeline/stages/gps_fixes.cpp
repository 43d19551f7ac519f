#include "processing/pipeline/stages/gps_fixes.hpp"

#include <cmath>
#include <memory>

namespace trolley::pipeline {

bool projection_from_manifest(const log::Manifest& m, const models::ProjectionSpec& fallback, models::ProjectionSpec& out,
                              bool& found, std::string& error) {
  found = false;
  out = fallback;
  const auto& ex = m.extras;
  if (!ex.is_object() || !ex.contains("projection") || !ex["projection"].is_object()) return true;
  const auto& j = ex["projection"];
  if (!j.contains("kind") || !j["kind"].is_string())
    return error = "manifest extras.projection: no \"kind\" (one of \"transverse-mercator\", \"utm\", \"local\")", false;
  const std::string kind = j["kind"].get<std::string>();
  if (kind == "transverse-mercator") out.kind = models::ProjectionSpec::Kind::TransverseMercator;
  else if (kind == "utm") out.kind = models::ProjectionSpec::Kind::Utm;
  else if (kind == "local") out.kind = models::ProjectionSpec::Kind::LocalCartesian;
  else
    return error = "manifest extras.projection.kind: unknown projection \"" + kind +
                   "\" (one of \"transverse-mercator\", \"utm\", \"local\")",
           false;
  auto num = [&](const char* k, double& v) {
    if (j.contains(k) && j[k].is_number()) v = j[k].get<double>();
  };
  num("lon0_deg", out.lon0_deg);
  num("lat0_deg", out.lat0_deg);
  num("k0", out.k0);
  num("false_easting_m", out.false_easting_m);
  num("false_northing_m", out.false_northing_m);
  num("a_m", out.a_m);
  num("f", out.f);
  num("origin_lat_deg", out.origin_lat_deg);
  num("origin_lon_deg", out.origin_lon_deg);
  num("origin_h_m", out.origin_h_m);
  if (j.contains("utm_zone") && j["utm_zone"].is_number_integer()) out.utm_zone = j["utm_zone"].get<int>();
  if (j.contains("utm_north") && j["utm_north"].is_boolean()) out.utm_north = j["utm_north"].get<bool>();
  found = true;
  return true;
}

bool gps_fixes(const RawRun& run, GpsTime t0, const ProcessingConfig& cfg, GpsFixes& out, std::string& error) {
  out = {};
  models::ProjectionSpec pspec = cfg.projection;
  if (cfg.projection_from_run && !projection_from_manifest(run.manifest, cfg.projection, pspec, out.projection_from_run, error))
    return false;
  std::unique_ptr<models::GridProjection> proj;
  try {
    proj = std::make_unique<models::GridProjection>(pspec);
  } catch (const std::exception& e) {
    return error = std::string("gps.projection: ") + e.what(), false;
  }
  // Orthometric heights (5.3.2): the receiver's, h - N(lat, lon) from a geoid grid, or h with
  // N(chainage) from control points subtracted per pass (chainage needs the odometer).
  using GeoidSource = GeoidSpec::Source;
  std::unique_ptr<models::GeoidGrid> geoid_grid;
  if (cfg.geoid.source == GeoidSource::Grid) {
    try {
      geoid_grid = std::make_unique<models::GeoidGrid>(cfg.geoid.grid_file);
    } catch (const std::exception& e) {
      return error = std::string("gps.geoid.grid_file: ") + e.what(), false;
    }
    out.geoid_grid = geoid_grid->description();
  }
  const double kNaN = std::nan("");
  for (const auto& e : run.gnss) {
    models::GpsSolution sol = models::solution_from_gga_quality(e.quality);
    Eigen::Vector3d p(kNaN, kNaN, kNaN);
    double H = std::isfinite(e.alt_msl_m) ? e.alt_msl_m : e.h_ellipsoid_m;
    if (cfg.geoid.source != GeoidSource::Receiver) {
      H = e.h_ellipsoid_m;
      if (!std::isfinite(H)) ++out.geoid_missing_h;  // no geoid separation / EHT from this receiver
      else if (geoid_grid) H -= geoid_grid->undulation_m(e.lat_deg, e.lon_deg);
    }
    if (cfg.use_pjk_grid && std::isfinite(e.grid_east_m)) {
      p = {e.grid_east_m, e.grid_north_m, H};
    } else if (std::isfinite(e.lat_deg) && std::isfinite(H)) {
      p = proj->forward(e.lat_deg, e.lon_deg, H);
    }
    const char* cls = sol == models::GpsSolution::Fixed ? "rtk_fixed" : sol == models::GpsSolution::Float ? "rtk_float"
                      : sol == models::GpsSolution::Dgps ? "dgps" : sol == models::GpsSolution::Single ? "single" : "invalid";
    out.quality_classes[cls]++;
    const auto s = models::gps_sigma(sol, e.hdop, cfg.gps_weights);
    if (!s.usable || !p.allFinite()) continue;
    out.fixes.push_back({e.epoch, (e.epoch - t0).seconds(), p, s, e.quality});
  }
  if (out.fixes.empty()) return error = "no usable GPS fix in the run (configuration P needs GPS)", false;
  return true;
}

}  // namespace trolley::pipeline
