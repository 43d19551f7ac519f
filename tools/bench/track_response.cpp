// track_response: the transfer function of the track parameters at short wavelengths (issue 13).
// For each speed and wavelength a straight test track with a sinusoid of that wavelength in
// cant, gauge, lift and slew is simulated (`trolley-sim log` + `truth`), walked forward and back,
// processed (`trolley-process run`) and the processed track.csv is projected onto the wave
// (processing/products/wave_fit.hpp), as the simulator's truth is: amplitude ratio processed /
// true and chainage lag (mm, positive = the processed wave lies behind the true one in the
// direction of travel) per quantity, wavelength, speed and direction. Gradient (from lift) and
// curvature (from slew) are reported as far as the trolley observes them. A 3 m triangular twist
// fault (4 mm) is then walked at each speed and its peak twist on a 3 m base compared with the
// truth's on the same chainage samples.
//
//   track_response [--speeds 0.5,1.2,2.0] [--wavelengths 2,3,5,9,15,25,50] [--config FILE]
//                  [--html FILE] [--jobs N] [--keep]
// Prints the tables; writes an HTML page with one chart per quantity (default
// track_response.html in the working directory). Not a test: the 5 m test is
// tests/integration/process/test_track_response.cpp.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "processing/products/table.hpp"
#include "processing/products/wave_fit.hpp"

namespace fs = std::filesystem;
using trolley::products::Table;

namespace {

constexpr double kAccel_m_s2 = 0.2;      // the scenarios' start/stop acceleration
constexpr double kStartChainage_m = 5.0;
constexpr double kTwistFaultMm = 4.0;    // issue 13: a triangular 3 m fault of 4 mm
constexpr double kTwistFaultLength_m = 3.0;

struct Quantity {
  const char* column;     // in track.csv and the truth file
  const char* label;
  const char* unit;
  bool target;            // cant and gauge: 0.95 - 1.05 at >= 3 m
};
const Quantity kQuantities[] = {
    {"cant_mm", "cant", "mm", true},
    {"gauge_mm", "gauge", "mm", true},
    {"twist_mm_per_m", "twist (3 m base)", "mm/m", false},
    {"gradient_mrad", "gradient", "mrad", false},
    {"curvature_per_m", "curvature", "1/m", false},
};
constexpr size_t kQ = std::size(kQuantities);

// The runs: cant, gauge and lift waves together (they do not interact); slew alone, since its
// curvature enters the cant reading as a centripetal acceleration v^2 kappa / g that the
// processing removes with the curvature it knows (at 2 m/s the slew wave here makes 0.3 mm of
// apparent cant); the twist fault.
enum class Kind { Waves, Slew, Fault };
constexpr size_t kCurvature = 4;  // index in kQuantities: from the Slew run

struct Case {
  Kind kind = Kind::Waves;
  double speed_m_s = 0;
  double wavelength_m = 0;
  fs::path dir;
  bool ok = false;
  // [quantity][direction 0 fwd, 1 bwd]
  double ratio[kQ][2] = {};
  double lag_mm[kQ][2] = {};
  double twist_peak[2] = {NAN, NAN}, twist_peak_true[2] = {NAN, NAN};
  double cant_from_curvature_mm[2] = {NAN, NAN};  // Slew: processed cant wave, truth has none
};

double accel_distance(double v) { return v * v / (2 * kAccel_m_s2); }

// Length of the cruise: at least eight waves and 60 m. The phase of a 50 m wave from four waves
// was good to only about 30 mm of chainage (the smoothed cant's 0.03 mm noise, correlated over
// metres, against the 2 mm wave); eight halve that.
double cruise_length(const Case& c) { return c.kind != Kind::Fault ? std::max(60.0, 8 * c.wavelength_m) : 40.0; }

std::string scenario_text(const Case& c) {
  const double margin = accel_distance(c.speed_m_s) + 5.0;
  const double end = kStartChainage_m + 2 * margin + cruise_length(c);
  const double length = end + 10.0;
  std::ostringstream s;
  s.precision(10);
  s << "name = \"track-response\"\n"
    << "[track]\nstart_E_m = 600100.0\nstart_N_m = 200200.0\nstart_azimuth_rad = 0.7853981633974483\n"
    << "start_H_m = 540.0\nstart_grade = 0.002\n"
    << "elements = [ { type = \"line\", length_m = " << length << " } ]\n";
  s << "[track_errors]\n";
  const double lam = c.wavelength_m, k = 2 * std::numbers::pi / lam;
  if (c.kind == Kind::Waves) {
    // Amplitudes: cant and gauge 2 mm (100 times the smoothed products' noise, so that the phase
    // of a 50 m wave is good to about 10 mm of chainage; well inside the sensors' range); lift for
    // 1 mrad of gradient.
    s << "cant = { sinusoids = [ { amplitude_mm = 2.0, wavelength_m = " << lam << " } ] }\n"
      << "gauge = { sinusoids = [ { amplitude_mm = 2.0, wavelength_m = " << lam << ", phase_rad = 0.5 } ] }\n"
      << "lift = { sinusoids = [ { amplitude_mm = " << 1.0 / k << ", wavelength_m = " << lam << ", phase_rad = 1.0 } ] }\n";
  } else if (c.kind == Kind::Slew) {
    // 5e-4 1/m of curvature (R = 2 km).
    s << "slew = { sinusoids = [ { amplitude_mm = " << 1e3 * 5e-4 / (k * k) << ", wavelength_m = " << lam
      << ", phase_rad = 1.5 } ] }\n";
  } else {
    s << "twists = [ { chainage_m = " << std::round(0.5 * (kStartChainage_m + end)) << ", length_m = " << kTwistFaultLength_m
      << ", cant_mm = " << kTwistFaultMm << " } ]\n";
  }
  s << "[motion]\nstart_chainage_m = " << kStartChainage_m << "\naccel_m_s2 = " << kAccel_m_s2 << "\nsegments = [\n"
    << "  { type = \"stop\", duration_s = 10.0 },\n"
    << "  { type = \"walk\", to_chainage_m = " << end << ", speed_m_s = " << c.speed_m_s << " },\n"
    << "  { type = \"stop\", duration_s = 5.0 },\n"
    << "  { type = \"walk\", to_chainage_m = " << kStartChainage_m << ", speed_m_s = " << c.speed_m_s << " },\n"
    << "  { type = \"stop\", duration_s = 5.0 },\n]\n";
  return s.str();
}

bool sh(const std::string& cmd) { return std::system(cmd.c_str()) == 0; }

// The truth at a GPS time, linearly between its rows (100 Hz).
struct TruthAtTime {
  const Table& T;
  double at(const char* column, double t) const {
    const auto& tt = T.col("t_gps_s");
    if (tt.size() < 2 || !(t >= tt.front()) || !(t <= tt.back())) return NAN;
    const size_t b = std::min(static_cast<size_t>(std::upper_bound(tt.begin(), tt.end(), t) - tt.begin()), tt.size() - 1);
    const size_t a = b - 1;
    const double w = (t - tt[a]) / (tt[b] - tt[a]);
    const auto& y = T.col(column);
    return y[a] + w * (y[b] - y[a]);
  }
};

// Processed and true values are compared at the same GPS time (the processed chainage has its
// own origin); the abscissa of both fits is the true chainage at that time. Each pass's
// direction is the sign of its chainage change over time.
void analyse(Case& c, const Table& track, const Table& truth) {
  const TruthAtTime tr{truth};
  const double margin = accel_distance(c.speed_m_s) + 5.0;
  const double lo = kStartChainage_m + margin, hi = lo + cruise_length(c);
  const auto& pass = track.col("pass");
  const auto& tg = track.col("t_gps_s");
  std::map<int, std::vector<size_t>> by_pass;
  for (size_t i = 0; i < track.rows(); ++i)
    if (std::isfinite(pass[i]) && std::isfinite(tg[i])) by_pass[static_cast<int>(pass[i])].push_back(i);
  for (const auto& [p, all] : by_pass) {
    if (all.size() < 20) continue;
    const auto [first, last] = std::minmax_element(all.begin(), all.end(), [&](size_t x, size_t y) { return tg[x] < tg[y]; });
    const int dir = tr.at("chainage_m", tg[*last]) > tr.at("chainage_m", tg[*first]) ? 0 : 1;
    std::vector<double> l;
    std::vector<size_t> rows;
    for (size_t i : all) {
      const double ct = tr.at("chainage_m", tg[i]);
      if (ct >= lo && ct <= hi) l.push_back(ct), rows.push_back(i);
    }
    if (c.kind == Kind::Slew) {
      std::vector<double> yp, yt;
      for (size_t i : rows) yp.push_back(track.col("curvature_per_m")[i]), yt.push_back(tr.at("curvature_per_m", tg[i]));
      const auto fp = trolley::products::fit_wave(l, yp, c.wavelength_m);
      const auto ft = trolley::products::fit_wave(l, yt, c.wavelength_m);
      c.ratio[kCurvature][dir] = fp.samples && ft.samples ? fp.amplitude / ft.amplitude : NAN;
      const double d = trolley::products::chainage_lag_m(fp, ft, c.wavelength_m);
      c.lag_mm[kCurvature][dir] = 1e3 * (dir == 0 ? d : -d);
      std::vector<double> cant;
      for (size_t i : rows) cant.push_back(track.col("cant_mm")[i]);
      c.cant_from_curvature_mm[dir] = trolley::products::fit_wave(l, cant, c.wavelength_m).amplitude;
    } else if (c.kind == Kind::Waves) {
      for (size_t q = 0; q < kCurvature; ++q) {
        std::vector<double> yp, yt;
        for (size_t i : rows) yp.push_back(track.col(kQuantities[q].column)[i]), yt.push_back(tr.at(kQuantities[q].column, tg[i]));
        const auto fp = trolley::products::fit_wave(l, yp, c.wavelength_m);
        const auto ft = trolley::products::fit_wave(l, yt, c.wavelength_m);
        // No ratio where the truth has no wave: twist over a base of one wavelength (3 m) is zero.
        c.ratio[q][dir] = fp.samples && ft.samples && ft.amplitude > 1e-3 ? fp.amplitude / ft.amplitude : NAN;
        // Behind in the direction of travel: at larger chainage forward, smaller backward.
        const double d = trolley::products::chainage_lag_m(fp, ft, c.wavelength_m);
        c.lag_mm[q][dir] = 1e3 * (dir == 0 ? d : -d);
      }
    } else {
      double pk = 0, pt = 0;
      for (size_t i : rows) {
        pk = std::max(pk, std::abs(track.col("twist_mm_per_m")[i]));
        pt = std::max(pt, std::abs(tr.at("twist_mm_per_m", tg[i])));
      }
      c.twist_peak[dir] = pk, c.twist_peak_true[dir] = pt;
    }
  }
}

void run_case(Case& c, const std::string& config_arg) {
  fs::create_directories(c.dir);
  const fs::path sc = c.dir / "scenario.toml";
  std::ofstream(sc) << scenario_text(c);
  const std::string q = " >/dev/null 2>>" + (c.dir / "log.txt").string();
  if (!sh(std::string(TROLLEY_SIM_BIN) + " log " + sc.string() + " -o " + (c.dir / "run").string() + q) ||
      !sh(std::string(TROLLEY_SIM_BIN) + " truth " + sc.string() + " -o " + (c.dir / "truth.csv").string() + q) ||
      !sh(std::string(TROLLEY_PROCESS_BIN) + " run " + (c.dir / "run").string() + " -o " + (c.dir / "out").string() +
          config_arg + " --quiet" + q))
    return;
  std::string err;
  auto track = trolley::products::read_csv((c.dir / "out" / "track.csv").string(), err);
  auto truth = trolley::products::read_csv((c.dir / "truth.csv").string(), err);
  if (!track || !truth) return;
  analyse(c, *track, *truth);
  c.ok = true;
}

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream in(s);
  std::string x;
  while (std::getline(in, x, ',')) v.push_back(std::stod(x));
  return v;
}

// One SVG chart: amplitude ratio against wavelength (log axis), a line per speed and direction.
std::string chart(size_t q, const std::vector<Case>& cases, const std::vector<double>& speeds,
                  const std::vector<double>& lams) {
  const double W = 560, H = 300, x0 = 60, y0 = 20, w = W - 80, h = H - 70;
  const double lmin = std::log(lams.front()), lmax = std::log(lams.back());
  const double rmin = 0.0, rmax = 1.2;
  auto X = [&](double lam) { return x0 + w * (std::log(lam) - lmin) / (lmax - lmin); };
  auto Y = [&](double r) { return y0 + h * (1 - (std::clamp(r, rmin, rmax) - rmin) / (rmax - rmin)); };
  std::ostringstream s;
  s << "<svg width='" << W << "' height='" << H << "' style='font:12px sans-serif'>";
  s << "<text x='" << x0 << "' y='14' font-weight='bold'>" << kQuantities[q].label << ": processed / true amplitude</text>";
  for (double r = 0; r <= rmax + 1e-9; r += 0.2)
    s << "<line x1='" << x0 << "' x2='" << x0 + w << "' y1='" << Y(r) << "' y2='" << Y(r) << "' stroke='#ddd'/>"
      << "<text x='" << x0 - 30 << "' y='" << Y(r) + 4 << "'>" << r << "</text>";
  if (kQuantities[q].target)
    s << "<rect x='" << X(std::max(3.0, lams.front())) << "' y='" << Y(1.05) << "' width='" << x0 + w - X(std::max(3.0, lams.front()))
      << "' height='" << Y(0.95) - Y(1.05) << "' fill='#4c4' fill-opacity='0.2'/>";
  for (double lam : lams)
    s << "<line x1='" << X(lam) << "' x2='" << X(lam) << "' y1='" << y0 << "' y2='" << y0 + h << "' stroke='#eee'/>"
      << "<text x='" << X(lam) - 6 << "' y='" << y0 + h + 16 << "'>" << lam << "</text>";
  s << "<text x='" << x0 + w / 2 - 40 << "' y='" << H - 20 << "'>wavelength, m</text>";
  const char* colours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"};
  int line = 0;
  for (size_t si = 0; si < speeds.size(); ++si) {
    for (int dir = 0; dir < 2; ++dir, ++line) {
      std::ostringstream pts;
      for (const auto& c : cases)
        if (c.ok && c.kind == (q == kCurvature ? Kind::Slew : Kind::Waves) && c.speed_m_s == speeds[si] &&
            std::isfinite(c.ratio[q][dir]))
          pts << X(c.wavelength_m) << ',' << Y(c.ratio[q][dir]) << ' ';
      const char* col = colours[line % 6];
      s << "<polyline fill='none' stroke='" << col << "' stroke-width='2'" << (dir ? " stroke-dasharray='5,3'" : "")
        << " points='" << pts.str() << "'/>";
      s << "<text x='" << x0 + w - 120 << "' y='" << y0 + h - 10 - 14 * line << "' fill='" << col << "'>" << speeds[si]
        << " m/s " << (dir ? "backward" : "forward") << "</text>";
    }
  }
  s << "</svg>";
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<double> speeds = {0.5, 1.2, 2.0}, lams = {2, 3, 5, 9, 15, 25, 50};
  std::string config_arg, html = "track_response.html";
  unsigned jobs = std::max(1u, std::thread::hardware_concurrency());
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "track_response: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--speeds") speeds = parse_list(next());
    else if (a == "--wavelengths") lams = parse_list(next());
    else if (a == "--config") config_arg = " --config " + next();
    else if (a == "--html") html = next();
    else if (a == "--jobs") jobs = static_cast<unsigned>(std::max(1, std::stoi(next())));
    else if (a == "--keep") keep = true;
    else {
      std::printf("usage: track_response [--speeds LIST] [--wavelengths LIST] [--config FILE] [--html FILE] [--jobs N] [--keep]\n");
      return a == "--help" || a == "-h" ? 0 : 2;
    }
  }
  std::sort(lams.begin(), lams.end());
  const fs::path work = fs::temp_directory_path() / ("trolley-track-response-" + std::to_string(::getpid()));
  std::vector<Case> cases;
  for (double v : speeds) {
    for (Kind kind : {Kind::Waves, Kind::Slew}) {
      for (double lam : lams) {
        Case c;
        c.kind = kind, c.speed_m_s = v, c.wavelength_m = lam;
        cases.push_back(c);
      }
    }
    Case fault;
    fault.kind = Kind::Fault, fault.speed_m_s = v;
    cases.push_back(fault);
  }
  for (size_t i = 0; i < cases.size(); ++i) cases[i].dir = work / ("case" + std::to_string(i));
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (unsigned j = 0; j < jobs; ++j)
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < cases.size();) run_case(cases[i], config_arg);
    });
  for (auto& t : pool) t.join();

  int status = 0;
  std::printf("track_response: processed / true amplitude and chainage lag (mm, + = behind in the direction of travel)\n");
  std::printf("targets (issue 13): cant, gauge 0.95-1.05 at >= 3 m, every speed, both directions; lag <= 20 mm\n");
  for (size_t q = 0; q < kQ; ++q) {
    std::printf("\n%-16s speed dir ", kQuantities[q].label);
    for (double lam : lams) std::printf(" %11.0f m", lam);
    std::printf("\n");
    for (double v : speeds) {
      for (int dir = 0; dir < 2; ++dir) {
        std::printf("%-16s %5.1f %s ", "", v, dir ? "bwd" : "fwd");
        for (const auto& c : cases) {
          if (c.kind != (q == kCurvature ? Kind::Slew : Kind::Waves) || c.speed_m_s != v) continue;
          if (!c.ok) {
            std::printf(" %13s", "FAILED");
            status = 1;
            continue;
          }
          const bool miss = kQuantities[q].target && c.wavelength_m >= 3 &&
                            (!(c.ratio[q][dir] >= 0.95 && c.ratio[q][dir] <= 1.05) || !(std::abs(c.lag_mm[q][dir]) <= 20));
          std::printf(" %5.3f/%+5.0f%s", c.ratio[q][dir], c.lag_mm[q][dir], miss ? "*" : " ");
        }
        std::printf("\n");
      }
    }
  }
  std::printf("\napparent cant from a 5e-4 1/m curvature wave (centripetal v^2 kappa / g left in), amplitude mm:\n");
  for (double v : speeds) {
    for (int dir = 0; dir < 2; ++dir) {
      std::printf("%-16s %5.1f %s ", "", v, dir ? "bwd" : "fwd");
      for (const auto& c : cases)
        if (c.kind == Kind::Slew && c.speed_m_s == v) std::printf(" %11.3f  ", c.cant_from_curvature_mm[dir]);
      std::printf("\n");
    }
  }
  std::printf("\n(* = outside the target)\n\ntwist fault (triangular, %.0f m, %.0f mm), peak twist on a 3 m base, processed / true:\n",
              kTwistFaultLength_m, kTwistFaultMm);
  for (const auto& c : cases) {
    if (c.kind != Kind::Fault) continue;
    for (int dir = 0; dir < 2; ++dir)
      std::printf("  %.1f m/s %s: %.3f / %.3f mm/m = %.3f%s\n", c.speed_m_s, dir ? "bwd" : "fwd", c.twist_peak[dir],
                  c.twist_peak_true[dir], c.twist_peak[dir] / c.twist_peak_true[dir],
                  std::abs(c.twist_peak[dir] / c.twist_peak_true[dir] - 1) <= 0.05 ? "" : "  (target within 5 %)");
  }
  std::ofstream page(html);
  page << "<!doctype html><meta charset='utf-8'><title>trolley track response</title>"
       << "<body style='font:14px sans-serif'><h2>Transfer function of the track parameters</h2>"
       << "<p>Processed / true amplitude of a sinusoid in the track, per wavelength; solid forward, dashed backward. "
          "Green: the target band of cant and gauge (0.95-1.05 at wavelengths of 3 m and more).</p>"
       << "<div style='display:flex;flex-wrap:wrap'>";
  for (size_t q = 0; q < kQ; ++q) page << chart(q, cases, speeds, lams);
  page << "</div></body>\n";
  std::printf("\nchart: %s\n", html.c_str());
  if (!keep) fs::remove_all(work);
  else std::printf("work files kept in %s\n", work.c_str());
  return status;
}
