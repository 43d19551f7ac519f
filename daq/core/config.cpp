#include "daq/core/config.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "timing/utc.hpp"

namespace trolley::daq {
namespace {

/// Reads one TOML table strictly: every key taken is remembered, finish() reports the rest as
/// unknown. Errors carry the line of the offending value (or of the table for missing keys).
class TableReader {
 public:
  TableReader(const toml::table& t, std::string prefix, const std::string& file,
              std::vector<std::string>& errors)
      : t_(t), prefix_(std::move(prefix)), file_(file), errors_(errors) {}

  void error_at(const toml::source_region& where, std::string_view key, std::string_view reason) {
    std::ostringstream s;
    s << file_ << ":" << where.begin.line << ": " << full(key) << ": " << reason;
    errors_.push_back(s.str());
  }
  void error(std::string_view key, std::string_view reason) {
    const toml::node* n = t_.get(key);
    error_at(n ? n->source() : t_.source(), key, reason);
  }
  std::string full(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
  }
  const toml::node* take(std::string_view key) {
    used_.insert(std::string(key));
    return t_.get(key);
  }
  bool has(std::string_view key) const { return t_.contains(key); }

  void str(std::string_view key, std::string& out, bool required = false) {
    const toml::node* n = take(key);
    if (!n) {
      if (required) error(key, "missing (required)");
      return;
    }
    if (auto v = n->value<std::string>()) out = *v;
    else error(key, "must be a string");
  }
  void path(std::string_view key, std::filesystem::path& out, bool required = false) {
    std::string s = out.string();
    str(key, s, required);
    out = s;
  }
  void boolean(std::string_view key, bool& out) {
    const toml::node* n = take(key);
    if (!n) return;
    if (auto v = n->as_boolean()) out = v->get();
    else error(key, "must be true or false");
  }
  template <class I>
  void integer(std::string_view key, I& out, int64_t lo, int64_t hi) {
    const toml::node* n = take(key);
    if (!n) return;
    auto v = n->as_integer();
    if (!v) return error(key, "must be an integer");
    const int64_t x = v->get();
    if (x < lo || x > hi) {
      return error(key, "out of range (" + std::to_string(lo) + ".." + std::to_string(hi) + ")");
    }
    out = static_cast<I>(x);
  }
  /// A number (integer or float) in [lo, hi].
  bool number(std::string_view key, double& out, double lo, double hi) {
    const toml::node* n = take(key);
    if (!n) return false;
    double x = 0;
    if (auto i = n->as_integer()) x = static_cast<double>(i->get());
    else if (auto f = n->as_floating_point()) x = f->get();
    else {
      error(key, "must be a number");
      return false;
    }
    if (!std::isfinite(x) || x < lo || x > hi) {
      std::ostringstream s;
      s << "out of range (" << lo << ".." << hi << ")";
      error(key, s.str());
      return false;
    }
    out = x;
    return true;
  }
  /// A duration given as a number of `unit_s` seconds (e.g. key "fdatasync_interval_ms").
  void duration(std::string_view key, Duration& out, double unit_s, double lo, double hi) {
    double x = out.seconds() / unit_s;
    if (number(key, x, lo, hi)) out = Duration::from_seconds(x * unit_s);
  }
  /// A size in MiB or KiB (`unit` bytes).
  void size(std::string_view key, uint64_t& out, uint64_t unit, double lo, double hi) {
    double x = static_cast<double>(out) / static_cast<double>(unit);
    if (number(key, x, lo, hi)) out = static_cast<uint64_t>(std::llround(x * static_cast<double>(unit)));
  }
  void one_of(std::string_view key, std::string& out, std::initializer_list<std::string_view> allowed) {
    const toml::node* n = take(key);
    if (!n) return;
    auto v = n->value<std::string>();
    if (!v) return error(key, "must be a string");
    for (auto a : allowed) {
      if (*v == a) {
        out = *v;
        return;
      }
    }
    std::string list;
    for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    error(key, "unknown value \"" + *v + "\" (expected one of: " + list + ")");
  }
  const toml::table* subtable(std::string_view key) {
    const toml::node* n = take(key);
    if (!n) return nullptr;
    if (auto tt = n->as_table()) return tt;
    error(key, "must be a table");
    return nullptr;
  }
  /// Reports every key that was not taken.
  void finish() {
    for (auto&& [k, v] : t_) {
      if (!used_.count(std::string(k.str()))) {
        std::ostringstream s;
        s << file_ << ":" << k.source().begin.line << ": " << full(k.str()) << ": unknown key";
        errors_.push_back(s.str());
      }
    }
  }

 private:
  const toml::table& t_;
  std::string prefix_;
  const std::string& file_;
  std::vector<std::string>& errors_;
  std::set<std::string> used_;
};

void read_serial(TableReader& r, SerialSettings& s, bool required) {
  r.str("device", s.device, required);
  r.integer("baud", s.baud, 50, 4000000);
  r.integer("data_bits", s.data_bits, 5, 8);
  std::string parity = s.parity == 'E' ? "even" : s.parity == 'O' ? "odd" : "none";
  r.one_of("parity", parity, {"none", "even", "odd"});
  s.parity = parity == "even" ? 'E' : parity == "odd" ? 'O' : 'N';
  r.integer("stop_bits", s.stop_bits, 1, 2);
  r.boolean("rs485", s.rs485);
}

void read_tcp(TableReader& r, TcpSettings& t) {
  r.str("host", t.host, true);
  r.integer("port", t.port, 1, 65535);
  if (!r.has("port")) r.error("port", "missing (required)");
  r.duration("connect_timeout_ms", t.connect_timeout, 1e-3, 1, 60000);
}

void read_modbus(TableReader& r, Transport& tr) {
  std::string mode = "tcp";
  r.one_of("transport", mode, {"tcp", "rtu"});
  if (mode == "tcp") {
    tr.kind = Transport::Kind::ModbusTcp;
    read_tcp(r, tr.tcp);
  } else {
    tr.kind = Transport::Kind::ModbusRtu;
    tr.serial.baud = 9600;
    read_serial(r, tr.serial, true);
  }
  r.integer("unit_id", tr.unit_id, 0, 247);
  r.duration("response_timeout_ms", tr.response_timeout, 1e-3, 1, 10000);
  r.integer("retries", tr.retries, 0, 10);
}

/// The default ADC channel set (thesis ch. 4.1, the Swiss Trolley's eight channels) on the
/// ADAM-6017-style map of drivers/adc/README.md.
std::vector<AdcChannelConfig> default_adc_channels() {
  const char* names[] = {"incl_cross", "incl_long", "gauge_left", "gauge_right",
                         "pt100_box",  "pt100_ambient", "ref_4v8", "ground"};
  std::vector<AdcChannelConfig> v;
  for (int i = 0; i < 8; ++i) {
    AdcChannelConfig c;
    c.name = names[i];
    c.address = i;
    c.iio_channel = "in_voltage" + std::to_string(i);
    v.push_back(c);
  }
  return v;
}

void read_channels(TableReader& r, SensorConfig& s, const std::string& file,
                   std::vector<std::string>& errors, bool modbus) {
  s.channels = default_adc_channels();
  const toml::node* n = r.take("channels");
  if (!n) return;
  const toml::array* arr = n->as_array();
  if (!arr || arr->empty() || arr->size() > 32) {
    r.error("channels", "must be an array of 1..32 tables");
    return;
  }
  s.channels.clear();
  std::set<std::string> names;
  for (size_t i = 0; i < arr->size(); ++i) {
    const toml::table* ct = (*arr)[i].as_table();
    const std::string prefix = r.full("channels") + "[" + std::to_string(i) + "]";
    if (!ct) {
      std::ostringstream m;
      m << file << ":" << (*arr)[i].source().begin.line << ": " << prefix << ": must be a table";
      errors.push_back(m.str());
      continue;
    }
    TableReader cr(*ct, prefix, file, errors);
    AdcChannelConfig c;
    c.address = static_cast<int>(i);
    cr.str("name", c.name, true);
    if (!c.name.empty() && !valid_name(c.name)) cr.error("name", "must match [A-Za-z0-9._-]{1,64}");
    if (!names.insert(c.name).second) cr.error("name", "duplicate channel name");
    cr.integer("address", c.address, 0, 65535);
    if (!modbus) {
      c.iio_channel = "in_voltage" + std::to_string(i);
      cr.str("iio_channel", c.iio_channel);
    }
    if (modbus) {
      cr.integer("function", c.function, 3, 4);
      cr.number("raw_min", c.raw_min, -2147483648.0, 4294967295.0);
      cr.number("raw_max", c.raw_max, -2147483648.0, 4294967295.0);
      cr.number("volts_min", c.volts_min, -1000, 1000);
      cr.number("volts_max", c.volts_max, -1000, 1000);
      if (c.raw_min == c.raw_max) cr.error("raw_max", "must differ from raw_min");
    }
    cr.finish();
    s.channels.push_back(c);
  }
}

void read_sensor(const toml::table& t, size_t index, Config& cfg, const std::string& file,
                 std::vector<std::string>& errors) {
  SensorConfig s;
  s.line = static_cast<int>(t.source().begin.line);
  TableReader r(t, "sensor[" + std::to_string(index) + "]", file, errors);
  r.str("name", s.name, true);
  if (!s.name.empty() && !valid_name(s.name)) r.error("name", "must match [A-Za-z0-9._-]{1,64}");
  for (const auto& other : cfg.sensors) {
    if (other.name == s.name && !s.name.empty()) r.error("name", "duplicate sensor name");
  }
  r.str("kind", s.kind, true);
  r.boolean("enabled", s.enabled);
  r.integer("rt_priority", s.rt_priority, 0, 99);
  r.integer("cpu", s.cpu, -1, 1023);
  const auto& kinds = known_sensor_kinds();
  bool known = false;
  for (const auto& k : kinds) known |= k == s.kind;
  if (!s.kind.empty() && !known) {
    std::string list;
    for (const auto& k : kinds) list += (list.empty() ? "" : ", ") + k;
    r.error("kind", "unknown sensor kind \"" + s.kind + "\" (expected one of: " + list + ")");
  }
  if (s.kind == "nmea-gps") {
    std::string tr = "serial";
    r.one_of("transport", tr, {"serial", "tcp"});
    if (tr == "serial") {
      s.transport.kind = Transport::Kind::Serial;
      read_serial(r, s.transport.serial, true);
    } else {
      s.transport.kind = Transport::Kind::Tcp;
      read_tcp(r, s.transport.tcp);
    }
    r.boolean("time_source", s.time_source);
  } else if (s.kind == "adc-modbus") {
    read_modbus(r, s.transport);
    r.number("rate_hz", s.rate_hz, 5, 1000);
    read_channels(r, s, file, errors, true);
  } else if (s.kind == "adc-iio") {
    s.transport.kind = Transport::Kind::Iio;
    r.str("device", s.transport.iio_device, true);
    r.number("rate_hz", s.rate_hz, 5, 1000);
    read_channels(r, s, file, errors, false);
  } else if (s.kind.rfind("odometer-", 0) == 0 && known) {
    if (s.kind == "odometer-modbus") {
      read_modbus(r, s.transport);
      r.boolean("high_word_first", s.high_word_first);
    } else if (s.kind == "odometer-counter") {
      s.transport.kind = Transport::Kind::Counter;
      r.str("device", s.transport.counter_device, true);
      if (const toml::node* n = r.take("count_ids")) {
        const toml::array* a = n->as_array();
        s.transport.counter_ids.clear();
        if (!a || a->size() != 2) r.error("count_ids", "must be two count indices [left, right]");
        else
          for (const auto& e : *a) {
            auto v = e.value<int64_t>();
            if (!v || *v < 0 || *v > 255) r.error("count_ids", "indices must be integers 0..255");
            else s.transport.counter_ids.push_back(static_cast<int>(*v));
          }
      }
    } else {
      s.transport.kind = Transport::Kind::Gpio;
      r.str("chip", s.transport.gpio_chip, true);
      if (const toml::node* n = r.take("lines")) {
        const toml::array* a = n->as_array();
        if (!a || a->size() != 4) r.error("lines", "must be four line offsets [left_a, left_b, right_a, right_b]");
        else
          for (const auto& e : *a) {
            auto v = e.value<int64_t>();
            if (!v || *v < 0 || *v > 1023) r.error("lines", "offsets must be integers 0..1023");
            else s.transport.gpio_lines.push_back(static_cast<int>(*v));
          }
      } else {
        r.error("lines", "missing (required)");
      }
    }
    r.number("rate_hz", s.rate_hz, 1, 1000);
    r.integer("pulses_per_rev", s.pulses_per_rev, 1, 1000000);
    r.integer("quadrature", s.quadrature, 1, 4);
    if (s.quadrature == 3) r.error("quadrature", "must be 1, 2 or 4");
  }
  if (known) r.finish();
  std::ostringstream js;
  js << toml::json_formatter{t};
  s.details_json = js.str();
  cfg.sensors.push_back(std::move(s));
}

}  // namespace

const std::vector<std::string>& known_sensor_kinds() {
  static const std::vector<std::string> kinds = {"nmea-gps",        "adc-modbus",       "adc-iio",
                                                 "odometer-modbus", "odometer-counter", "odometer-gpio"};
  return kinds;
}

bool valid_name(std::string_view name) {
  if (name.empty() || name.size() > 64 || name.front() == '.') return false;
  for (char c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

std::optional<Config> parse_config(std::string_view text, const std::string& file,
                                   std::vector<std::string>& errors) {
  errors.clear();
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << file << ":" << e.source().begin.line << ": (syntax): " << e.description();
    errors.push_back(s.str());
    return std::nullopt;
  }
  Config cfg;
  cfg.file = file;
  cfg.text = std::string(text);
  TableReader top(root, "", file, errors);

  if (const toml::table* t = top.subtable("daemon")) {
    TableReader r(*t, "daemon", file, errors);
    r.path("calibration", cfg.daemon.calibration);
    r.boolean("mlockall", cfg.daemon.mlockall);
    r.integer("rt_priority", cfg.daemon.rt_priority, 0, 99);
    r.integer("cpu", cfg.daemon.cpu, -1, 1023);
    r.duration("status_interval_s", cfg.daemon.status_interval, 1.0, 0.1, 60);
    r.boolean("simulated", cfg.daemon.simulated);
    r.finish();
  }
  if (const toml::table* t = top.subtable("control")) {
    TableReader r(*t, "control", file, errors);
    r.path("socket", cfg.control.socket);
    if (cfg.control.socket.empty()) r.error("socket", "must not be empty");
    // sockaddr_un.sun_path holds 108 bytes including the terminator.
    if (cfg.control.socket.string().size() > 107) r.error("socket", "path longer than 107 bytes");
    r.str("group", cfg.control.group);
    r.integer("max_clients", cfg.control.max_clients, 1, 64);
    r.finish();
  }
  if (const toml::table* t = top.subtable("logging")) {
    TableReader r(*t, "logging", file, errors);
    r.path("data_dir", cfg.logging.data_dir);
    if (cfg.logging.data_dir.empty()) r.error("data_dir", "must not be empty");
    r.size("ring_kib", cfg.logging.ring_bytes, 1024, 64, 1024 * 1024);
    r.duration("fdatasync_interval_ms", cfg.logging.fdatasync_interval, 1e-3, 1, 60000);
    r.size("segment_max_mib", cfg.logging.segment_max_bytes, 1u << 20, 1, 4096);
    r.duration("segment_max_duration_s", cfg.logging.segment_max_duration, 1.0, 1, 86400);
    r.size("min_free_disk_mib", cfg.logging.min_free_bytes, 1u << 20, 0, 1e7);
    r.finish();
  }
  if (const toml::table* t = top.subtable("timing")) {
    TableReader r(*t, "timing", file, errors);
    r.one_of("pps", cfg.timing.pps, {"none", "socket", "kernel", "gpio"});
    r.str("pps_path", cfg.timing.pps_path, cfg.timing.pps != "none");
    r.integer("pps_gpio_line", cfg.timing.pps_gpio_line, -1, 1023);
    if (cfg.timing.pps == "gpio" && cfg.timing.pps_gpio_line < 0) r.error("pps_gpio_line", "missing (required for pps = \"gpio\")");
    r.boolean("pps_clear_edge", cfg.timing.pps_clear_edge);
    r.duration("pair_window_min_ms", cfg.timing.pair_min, 1e-3, 0, 999);
    r.duration("pair_window_max_ms", cfg.timing.pair_max, 1e-3, 1, 999);
    if (cfg.timing.pair_min >= cfg.timing.pair_max) r.error("pair_window_max_ms", "must be greater than pair_window_min_ms");
    r.integer("lock_min_pulses", cfg.timing.lock_min_pulses, 2, 60);
    r.integer("leap_seconds", cfg.timing.leap_seconds, -1, 100);
    if (cfg.timing.leap_seconds >= 0) {
      const int table = timing::gps_minus_utc_at_utc(unix_now().ns() / 1'000'000'000 - 315964800);  // utc_count: since 1980-01-06
      if (table != cfg.timing.leap_seconds) {
        r.error("leap_seconds", "GPS-UTC " + std::to_string(cfg.timing.leap_seconds) + " s disagrees with the built-in table (" +
                                    std::to_string(table) + " s today); update the software or remove the key");
      }
    }
    r.integer("rt_priority", cfg.timing.rt_priority, 0, 99);
    r.integer("cpu", cfg.timing.cpu, -1, 1023);
    r.finish();
  }
  if (const toml::node* n = top.take("sensor")) {
    const toml::array* arr = n->as_array();
    if (!arr) {
      top.error("sensor", "must be an array of tables ([[sensor]])");
    } else {
      for (size_t i = 0; i < arr->size(); ++i) {
        if (const toml::table* st = (*arr)[i].as_table()) read_sensor(*st, i, cfg, file, errors);
        else top.error("sensor", "must be an array of tables ([[sensor]])");
      }
    }
  }
  top.finish();
  if (!errors.empty()) return std::nullopt;
  return cfg;
}

std::optional<Config> load_config(const std::filesystem::path& file, std::vector<std::string>& errors) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    errors = {file.string() + ": cannot read: " + std::strerror(errno)};
    return std::nullopt;
  }
  std::ostringstream s;
  s << in.rdbuf();
  return parse_config(s.str(), file.string(), errors);
}

}  // namespace trolley::daq
