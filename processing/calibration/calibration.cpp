#include "processing/calibration/calibration.hpp"
#include "processing/calibration/schema.hpp"
#include "processing/numeric/numeric.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace trolley::calibration {
namespace {

using numeric::kPi;

using namespace toml_schema;

void schema(SchemaReader& r, Calibration& c) {
  r.key("calibration.trolley", string(c.trolley));
  r.key("calibration.date", string(c.date));
  r.key("adc.reference_channel", integer(c.reference_channel, 0, 63));
  r.key("adc.ground_channel", integer(c.ground_channel, 0, 63));
  r.key("adc.reference_nominal_v", number(c.reference_nominal_v, 0.1, 10.0));
  r.key("adc.reference_tolerance_v", number(c.reference_tolerance_v, 0.0, 5.0));
  r.key("inclinometer.delta_rad", number(c.delta_rad, -0.2, 0.2));
  r.key("inclinometer.epsilon_rad", number(c.epsilon_rad, kPi / 2 - 0.2, kPi / 2 + 0.2));
  auto incl = [&](const std::string& n, Inclinometer& s) {
    r.key("inclinometer." + n + ".channel", integer(s.curve.channel, 0, 63));
    r.key("inclinometer." + n + ".gain_rad", number(s.curve.gain, -10.0, 10.0));
    r.key("inclinometer." + n + ".offset_rad", number(s.curve.offset, -10.0, 10.0));
    r.key("inclinometer." + n + ".response_time_s", number(s.response_time_s, 0.0, 5.0));
  };
  incl("cross", c.cross);
  incl("long", c.longitudinal);
  auto lever = [&](const std::string& n, GaugeLever& s) {
    r.key("gauge_lever." + n + ".channel", integer(s.curve.channel, 0, 63));
    r.key("gauge_lever." + n + ".gain_rad", number(s.curve.gain, -10.0, 10.0));
    r.key("gauge_lever." + n + ".offset_rad", number(s.curve.offset, -10.0, 10.0));
    r.key("gauge_lever." + n + ".lever_length_m", number(s.lever_length_m, 0.01, 1.0));
  };
  lever("left", c.lever_left);
  lever("right", c.lever_right);
  r.key("gauge.base_m", number(c.gauge_base_m, 0.5, 2.0));
  r.key("gauge.nominal_mm", number(c.gauge_nominal_mm, 500.0, 2000.0));
  r.key("gauge.calibration_temperature_c", number(c.calibration_temperature_c, -50.0, 80.0));
  r.key("gauge.dilatation_per_c", number(c.dilatation_per_c, 0.0, 1e-3));
  auto pt = [&](const std::string& n, Characteristic& s) {
    r.key("pt100." + n + ".channel", integer(s.channel, 0, 63));
    r.key("pt100." + n + ".gain_c", number(s.gain, -1000.0, 1000.0));
    r.key("pt100." + n + ".offset_c", number(s.offset, -1000.0, 1000.0));
  };
  pt("box", c.pt100_box);
  pt("ambient", c.pt100_ambient);
  r.key("odometer.counts_per_rev", integer(c.counts_per_rev, 1, 1 << 24));
  r.key("odometer.wheel_radius_left_m", number(c.wheel_radius_left_m, 0.005, 1.0));
  r.key("odometer.wheel_radius_right_m", number(c.wheel_radius_right_m, 0.005, 1.0));
  r.key("boresight.antenna_body_m", vec3(c.antenna_body_m, 10.0));
  r.key("boresight.prism_body_m", vec3(c.prism_body_m, 10.0));
  r.key("trolley.wheelbase_m", number(c.wheelbase_m, 0.2, 5.0));
  r.key("trolley.cant_base_mm", number(c.cant_base_mm, 500.0, 2500.0));
}

}  // namespace

ParseResult parse(std::string_view text, std::string_view source_name) {
  ParseResult out;
  toml_schema::SchemaReader reader{std::string(source_name)};
  schema(reader, out.calibration);
  if (!reader.parse_and_run(text, out.error)) return out;
  const auto& c = out.calibration;
  if (c.reference_channel == c.ground_channel) {
    out.error = std::string(source_name) + ":0: adc.ground_channel: equals reference_channel";
    return out;
  }
  out.ok = true;
  return out;
}

ParseResult load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    ParseResult r;
    r.error = path + ":0: (file): cannot open";
    return r;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  return parse(ss.str(), path);
}

std::string to_toml(const Calibration& c) {
  std::ostringstream o;
  o << std::setprecision(17);
  auto q = [](const std::string& s) {
    std::string r = "\"";
    for (char ch : s) {
      if (ch == '"' || ch == '\\') r += '\\';
      r += ch;
    }
    return r + "\"";
  };
  auto v3 = [](const std::array<double, 3>& v) {
    std::ostringstream s;
    s << std::setprecision(17) << "[" << v[0] << ", " << v[1] << ", " << v[2] << "]";
    return s.str();
  };
  o << "[calibration]\ntrolley = " << q(c.trolley) << "\ndate = " << q(c.date) << "\n\n";
  o << "[adc]\nreference_channel = " << c.reference_channel << "\nground_channel = " << c.ground_channel
    << "\nreference_nominal_v = " << c.reference_nominal_v << "\nreference_tolerance_v = "
    << c.reference_tolerance_v << "\n\n";
  o << "[inclinometer]\ndelta_rad = " << c.delta_rad << "\nepsilon_rad = " << c.epsilon_rad << "\n\n";
  auto incl = [&](const char* n, const Inclinometer& s) {
    o << "[inclinometer." << n << "]\nchannel = " << s.curve.channel << "\ngain_rad = " << s.curve.gain
      << "\noffset_rad = " << s.curve.offset << "\nresponse_time_s = " << s.response_time_s << "\n\n";
  };
  incl("cross", c.cross);
  incl("long", c.longitudinal);
  auto lever = [&](const char* n, const GaugeLever& s) {
    o << "[gauge_lever." << n << "]\nchannel = " << s.curve.channel << "\ngain_rad = " << s.curve.gain
      << "\noffset_rad = " << s.curve.offset << "\nlever_length_m = " << s.lever_length_m << "\n\n";
  };
  lever("left", c.lever_left);
  lever("right", c.lever_right);
  o << "[gauge]\nbase_m = " << c.gauge_base_m << "\nnominal_mm = " << c.gauge_nominal_mm
    << "\ncalibration_temperature_c = " << c.calibration_temperature_c
    << "\ndilatation_per_c = " << c.dilatation_per_c << "\n\n";
  auto pt = [&](const char* n, const Characteristic& s) {
    o << "[pt100." << n << "]\nchannel = " << s.channel << "\ngain_c = " << s.gain
      << "\noffset_c = " << s.offset << "\n\n";
  };
  pt("box", c.pt100_box);
  pt("ambient", c.pt100_ambient);
  o << "[odometer]\ncounts_per_rev = " << c.counts_per_rev << "\nwheel_radius_left_m = "
    << c.wheel_radius_left_m << "\nwheel_radius_right_m = " << c.wheel_radius_right_m << "\n\n";
  o << "[boresight]\nantenna_body_m = " << v3(c.antenna_body_m) << "\nprism_body_m = "
    << v3(c.prism_body_m) << "\n\n";
  o << "[trolley]\nwheelbase_m = " << c.wheelbase_m << "\ncant_base_mm = " << c.cant_base_mm << "\n";
  return o.str();
}

}  // namespace trolley::calibration
