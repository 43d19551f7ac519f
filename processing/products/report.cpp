#include "processing/products/report.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#ifndef TROLLEY_REPORT_ASSETS_BUILD
#define TROLLEY_REPORT_ASSETS_BUILD ""
#endif
#ifndef TROLLEY_REPORT_ASSETS_INSTALL
#define TROLLEY_REPORT_ASSETS_INSTALL ""
#endif

namespace trolley::products {
namespace fs = std::filesystem;
namespace {

bool read_file(const fs::path& p, std::string& out) {
  std::ifstream f(p, std::ios::binary);
  if (!f) return false;
  std::stringstream ss;
  ss << f.rdbuf();
  out = ss.str();
  return true;
}

// Text placed inside <script> or <style> must not contain a closing tag.
std::string guard_script(std::string s) {
  for (size_t pos = 0; (pos = s.find("</", pos)) != std::string::npos; pos += 3) s.replace(pos, 2, "<\\/");
  return s;
}
std::string html_escape(const std::string& s) {
  std::string r;
  for (char c : s) {
    switch (c) {
      case '<': r += "&lt;"; break;
      case '>': r += "&gt;"; break;
      case '&': r += "&amp;"; break;
      case '"': r += "&quot;"; break;
      default: r += c;
    }
  }
  return r;
}

// The charts: column, sigma column, axis label, scale factor from file units to display units.
struct ChartSpec {
  const char* id;
  const char* title;
  const char* column;
  const char* unit;
};
constexpr ChartSpec kCharts[] = {
    {"height", "Height H of the track axis", "H_m", "m"},
    {"cant", "Cant (on the cant base)", "cant_mm", "mm"},
    {"twist", "Twist", "twist_mm_per_m", "mm/m"},
    {"gauge", "Track gauge", "gauge_mm", "mm"},
    {"gradient", "Gradient", "gradient_mrad", "mrad"},
};

constexpr const char* kAppScript = R"JS(
(function () {
  "use strict";
  var errors = [];
  window.addEventListener("error", function (e) { errors.push(String(e.message)); status(); });
  function status() {
    document.body.dataset.status = errors.length ? "error: " + errors.join("; ") : "ok";
  }
  var D = window.TROLLEY_REPORT;
  var sync = uPlot.sync("trolley");
  var drawn = 0, points = 0;
  var colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];
  function width() { return Math.max(600, document.body.clientWidth - 40); }

  // Plan: northing against easting, one scatter/line series per pass (uPlot mode 2).
  (function plan() {
    var series = [{}], data = [null];
    D.passes.forEach(function (p, i) {
      series.push({ label: "pass " + p.pass_id, stroke: colours[i % colours.length],
                    paths: uPlot.paths.linear(), points: { show: false } });
      data.push([p.E_m, p.N_m]);
      p.E_m.forEach(function (x) { if (x !== null) points++; });
    });
    var el = document.getElementById("chart-plan");
    if (!points) return;
    new uPlot({ title: "Plan (E, N of the track axis)", mode: 2, width: width(), height: 420,
                scales: { x: { time: false }, y: {} },
                axes: [{ label: "E [m]", space: 110 }, { label: "N [m]", size: 90 }],
                series: series }, data, el);
    drawn++;
  })();

  D.charts.forEach(function (c) {
    var tables = [], series = [{ label: "chainage [m]" }], bands = [], n = 0;
    D.passes.forEach(function (p, i) {
      var v = p[c.column], s = p["sigma_" + c.column];
      if (!v) return;
      var hi = v.map(function (x, k) { return (x === null || !s || s[k] === null) ? null : x + s[k]; });
      var lo = v.map(function (x, k) { return (x === null || !s || s[k] === null) ? null : x - s[k]; });
      tables.push([p.chainage_m, v, hi, lo]);
      var col = colours[i % colours.length];
      var base = series.length;
      series.push({ label: "pass " + p.pass_id, stroke: col, width: 1.5 });
      series.push({ label: "+1σ", stroke: col + "55", width: 0.5 });
      series.push({ label: "−1σ", stroke: col + "55", width: 0.5 });
      bands.push({ series: [base + 1, base + 2], fill: col + "22" });
      v.forEach(function (x) { if (x !== null) n++; });
    });
    if (!n) return;  // a chart without a single value is not drawn, and not counted
    points += n;
    var data = uPlot.join(tables);
    var el = document.getElementById("chart-" + c.id);
    new uPlot({ title: c.title + " [" + c.unit + "]", width: width(), height: 260,
                cursor: { sync: { key: sync.key } },
                scales: { x: { time: false } },
                axes: [{ label: "chainage [m]" }, { label: c.unit, size: 70 }],
                series: series, bands: bands }, data, el);
    drawn++;
  });
  document.body.dataset.charts = String(drawn);
  document.body.dataset.points = String(points);
  status();
})();
)JS";

}  // namespace

std::string report_assets_dir() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("TROLLEY_REPORT_ASSETS")) candidates.emplace_back(env);
  candidates.emplace_back(TROLLEY_REPORT_ASSETS_BUILD);
  candidates.emplace_back(TROLLEY_REPORT_ASSETS_INSTALL);
  for (const auto& c : candidates) {
    std::error_code ec;
    if (!c.empty() && fs::exists(fs::path(c) / "uPlot.iife.min.js", ec)) return c;
  }
  return "";
}

bool write_report(const std::string& path, const ReportInput& in, const std::string& assets_dir,
                  std::string& error) {
  std::string js, css;
  if (assets_dir.empty() || !read_file(fs::path(assets_dir) / "uPlot.iife.min.js", js) ||
      !read_file(fs::path(assets_dir) / "uPlot.min.css", css)) {
    error = "report: uPlot assets not found (looked in '" + assets_dir +
            "'; set TROLLEY_REPORT_ASSETS to a folder holding uPlot.iife.min.js and uPlot.min.css, "
            "or run the build, which installs them with npm ci)";
    return false;
  }
  if (!in.track) {
    error = "report: no track table";
    return false;
  }
  const Table& t = *in.track;
  // Split rows by pass; NaN becomes null in JSON.
  std::map<long, std::vector<size_t>> rows_by_pass;
  const bool has_pass = t.has("pass");
  for (size_t r = 0; r < t.rows(); ++r)
    rows_by_pass[has_pass ? std::lround(t.col("pass")[r]) : 1].push_back(r);
  nlohmann::json passes = nlohmann::json::array();
  for (const auto& [pass, rows] : rows_by_pass) {
    nlohmann::json p;
    p["pass_id"] = pass;
    // uPlot wants ascending x within a series: backward passes are written in reverse.
    std::vector<size_t> ordered = rows;
    if (ordered.size() > 1 && t.col("chainage_m")[ordered.front()] > t.col("chainage_m")[ordered.back()])
      std::reverse(ordered.begin(), ordered.end());
    for (size_t c = 0; c < t.columns(); ++c) {
      nlohmann::json col = nlohmann::json::array();
      for (size_t r : ordered) {
        const double v = t.col(c)[r];
        if (std::isfinite(v)) col.push_back(v);
        else col.push_back(nullptr);
      }
      p[t.names()[c]] = std::move(col);
    }
    passes.push_back(std::move(p));
  }
  nlohmann::json charts = nlohmann::json::array();
  for (const auto& c : kCharts)
    if (t.has(c.column)) charts.push_back({{"id", c.id}, {"title", c.title}, {"column", c.column}, {"unit", c.unit}});
  nlohmann::json data = {{"title", in.title}, {"passes", passes}, {"charts", charts}};

  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>"
    << html_escape(in.title) << " — trolley report</title>\n<style>\n" << guard_script(css)
    << "\nbody{font-family:sans-serif;margin:20px;color:#222}table.summary{border-collapse:collapse;"
       "font-size:13px}table.summary td{border:1px solid #ccc;padding:2px 8px}h1{font-size:20px}"
       ".chart{margin:12px 0}\n</style></head>\n<body data-status=\"loading\">\n<h1>"
    << html_escape(in.title) << "</h1>\n<p>Drag on a chart to zoom along chainage, double-click to reset; the cursor is "
       "shared by all charts. Bands are ±1σ of the smoothed estimate.</p>\n<table class=\"summary\">\n";
  for (auto it = in.summary.begin(); it != in.summary.end(); ++it) {
    if (it->is_object() || it->is_array()) continue;
    h << "<tr><td>" << html_escape(it.key()) << "</td><td>"
      << html_escape(it->is_string() ? it->get<std::string>() : it->dump()) << "</td></tr>\n";
  }
  h << "</table>\n<div class=\"chart\" id=\"chart-plan\"></div>\n";
  for (const auto& c : kCharts) h << "<div class=\"chart\" id=\"chart-" << c.id << "\"></div>\n";
  h << "<script>\n" << guard_script(js) << "\n</script>\n<script>\nwindow.TROLLEY_REPORT = "
    << guard_script(data.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace))
    << ";\n</script>\n<script>\n" << kAppScript << "\n</script>\n</body></html>\n";

  std::ofstream f(path, std::ios::binary);
  f << h.str();
  f.close();
  if (!f) {
    error = path + ": cannot write";
    return false;
  }
  return true;
}

}  // namespace trolley::products
