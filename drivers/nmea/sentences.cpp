#include "drivers/nmea/sentences.hpp"

#include <charconv>
#include <cmath>

namespace trolley::nmea {
namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }

/// Thrown nowhere: decoding stops at the first error, recorded here.
struct Error {
  int field = -1;
  const char* reason = nullptr;
};

/// The comma-separated fields of a sentence body (address = field 0). A 130-character sentence
/// has at most 65 fields; more are impossible after framing but are ignored, not overrun.
class Fields {
 public:
  explicit Fields(std::string_view body) {
    size_t pos = 0;
    while (n_ < f_.size()) {
      const size_t comma = body.find(',', pos);
      if (comma == std::string_view::npos) {
        f_[n_++] = body.substr(pos);
        break;
      }
      f_[n_++] = body.substr(pos, comma - pos);
      pos = comma + 1;
    }
  }
  /// Missing trailing fields read as empty (= absent).
  std::string_view operator[](size_t i) const { return i < n_ ? f_[i] : std::string_view{}; }
  size_t size() const { return n_; }

 private:
  std::array<std::string_view, 80> f_{};
  size_t n_ = 0;
};

/// Decimal number: [+-]digits[.digits] or [+-].digits; no exponent, no inf/nan.
bool parse_number(std::string_view s, double& out) {
  if (s.empty()) return false;
  size_t i = 0;
  if (s[0] == '+' || s[0] == '-') i = 1;
  bool digits = false, dot = false;
  for (size_t k = i; k < s.size(); ++k) {
    if (is_digit(s[k])) digits = true;
    else if (s[k] == '.' && !dot) dot = true;
    else return false;
  }
  if (!digits) return false;
  const char* first = s.data() + (s[0] == '+' ? 1 : 0);
  const auto r = std::from_chars(first, s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_uint(std::string_view s, uint64_t max, uint64_t& out) {
  if (s.empty() || s.size() > 10) return false;
  out = 0;
  for (char c : s) {
    if (!is_digit(c)) return false;
    out = out * 10 + static_cast<uint64_t>(c - '0');
  }
  return out <= max;
}

int two_digits(std::string_view s, size_t at) { return (s[at] - '0') * 10 + (s[at + 1] - '0'); }

bool all_digits(std::string_view s) {
  for (char c : s)
    if (!is_digit(c)) return false;
  return !s.empty();
}

class Parser {
 public:
  Parser(const Fields& f, Error& e) : f_(f), e_(e) {}
  bool failed() const { return e_.reason != nullptr; }

  std::optional<double> number(size_t i, double min = -1e300, double max = 1e300) {
    const std::string_view s = f_[i];
    if (s.empty() || failed()) return std::nullopt;
    double v = 0;
    if (!parse_number(s, v)) return fail(i, "not a decimal number"), std::nullopt;
    if (v < min || v > max) return fail(i, "out of range"), std::nullopt;
    return v;
  }

  template <class T>
  std::optional<T> uint(size_t i, uint64_t max) {
    const std::string_view s = f_[i];
    if (s.empty() || failed()) return std::nullopt;
    uint64_t v = 0;
    if (!parse_uint(s, max, v)) return fail(i, "not an unsigned integer in range"), std::nullopt;
    return static_cast<T>(v);
  }

  std::optional<char> letter(size_t i, std::string_view allowed) {
    const std::string_view s = f_[i];
    if (s.empty() || failed()) return std::nullopt;
    if (s.size() != 1 || allowed.find(s[0]) == std::string_view::npos)
      return fail(i, "unexpected indicator letter"), std::nullopt;
    return s[0];
  }

  /// A unit field that must be empty or `unit`.
  void unit(size_t i, char u) {
    const std::string_view s = f_[i];
    if (!s.empty() && !(s.size() == 1 && s[0] == u)) fail(i, "unexpected unit");
  }

  /// hhmmss[.f...]
  std::optional<TimeOfDay> time(size_t i) {
    const std::string_view s = f_[i];
    if (s.empty() || failed()) return std::nullopt;
    if (s.size() < 6 || !all_digits(s.substr(0, 6))) return fail(i, "time not hhmmss[.s]"), std::nullopt;
    TimeOfDay t;
    const int h = two_digits(s, 0), m = two_digits(s, 2), sec = two_digits(s, 4);
    if (h > 23 || m > 59 || sec > 60) return fail(i, "time of day out of range"), std::nullopt;
    int64_t frac_ns = 0;
    if (s.size() > 6) {
      if (s[6] != '.' || !all_digits(s.substr(7))) return fail(i, "time not hhmmss[.s]"), std::nullopt;
      int64_t scale = 100000000;
      for (size_t k = 7; k < s.size() && scale > 0; ++k, scale /= 10) frac_ns += (s[k] - '0') * scale;
    }
    t.hour = static_cast<uint8_t>(h);
    t.minute = static_cast<uint8_t>(m);
    t.second_ns = int64_t{sec} * 1000000000 + frac_ns;
    return t;
  }

  /// ddmmyy, or mmddyy when `month_first`. Two-digit years: 80..99 -> 19xx, 00..79 -> 20xx.
  std::optional<Date> date6(size_t i, bool month_first) {
    const std::string_view s = f_[i];
    if (s.empty() || failed()) return std::nullopt;
    if (s.size() != 6 || !all_digits(s)) return fail(i, month_first ? "date not mmddyy" : "date not ddmmyy"), std::nullopt;
    const int a = two_digits(s, 0), b = two_digits(s, 2), yy = two_digits(s, 4);
    const int day = month_first ? b : a, month = month_first ? a : b;
    if (month < 1 || month > 12 || day < 1 || day > 31) return fail(i, "date out of range"), std::nullopt;
    Date d;
    d.year = static_cast<int16_t>(yy >= 80 ? 1900 + yy : 2000 + yy);
    d.month = static_cast<uint8_t>(month);
    d.day = static_cast<uint8_t>(day);
    return d;
  }

  /// (d)ddmm.mmmm + hemisphere -> signed degrees. Both empty = absent; one without the other is
  /// an error.
  std::optional<double> angle(size_t i, bool latitude) {
    const std::string_view v = f_[i], h = f_[i + 1];
    if (failed() || (v.empty() && h.empty())) return std::nullopt;
    if (v.empty() || h.empty()) return fail(v.empty() ? i : i + 1, "coordinate without hemisphere"), std::nullopt;
    double x = 0;
    if (!parse_number(v, x) || x < 0) return fail(i, "coordinate not dddmm.mmmm"), std::nullopt;
    const double deg = std::floor(x / 100.0);
    const double min = x - deg * 100.0;
    if (min >= 60.0) return fail(i, "minutes >= 60"), std::nullopt;
    const double d = deg + min / 60.0;
    if (d > (latitude ? 90.0 : 180.0)) return fail(i, "coordinate out of range"), std::nullopt;
    const char pos = latitude ? 'N' : 'E', neg = latitude ? 'S' : 'W';
    if (h.size() != 1 || (h[0] != pos && h[0] != neg)) return fail(i + 1, "bad hemisphere"), std::nullopt;
    return h[0] == neg ? -d : d;
  }

  void fail(size_t i, const char* reason) {
    if (!failed()) {
      e_.field = static_cast<int>(i);
      e_.reason = reason;
    }
  }

  std::string_view raw(size_t i) const { return f_[i]; }

 private:
  const Fields& f_;
  Error& e_;
};

// Field indices below count the address as 0, as NMEA documentation does.

Gga decode_gga(Parser& p) {
  Gga g;
  g.time = p.time(1);
  g.lat_deg = p.angle(2, true);
  g.lon_deg = p.angle(4, false);
  g.quality = p.uint<uint8_t>(6, 99);
  g.satellites = p.uint<uint8_t>(7, 255);
  g.hdop = p.number(8, 0.0, 1e4);
  g.alt_msl_m = p.number(9, -1e5, 1e8);
  p.unit(10, 'M');
  g.geoid_sep_m = p.number(11, -1e4, 1e4);
  p.unit(12, 'M');
  g.dgps_age_s = p.number(13, 0.0, 1e9);
  g.dgps_station = p.uint<uint16_t>(14, 65535);
  return g;
}

Rmc decode_rmc(Parser& p) {
  Rmc r;
  r.time = p.time(1);
  r.status = p.letter(2, "AV");
  r.lat_deg = p.angle(3, true);
  r.lon_deg = p.angle(5, false);
  r.speed_kn = p.number(7, 0.0, 1e6);
  r.course_true_deg = p.number(8, -360.0, 360.0);
  r.date = p.date6(9, false);
  r.magvar_deg = p.number(10, 0.0, 180.0);
  const std::optional<char> mv_dir = p.letter(11, "EW");
  if (r.magvar_deg && mv_dir == 'W') r.magvar_deg = -*r.magvar_deg;
  r.mode = p.letter(12, "ADEFMNPRS");
  r.nav_status = p.letter(13, "SCUVA");
  return r;
}

Zda decode_zda(Parser& p) {
  Zda z;
  z.time = p.time(1);
  const auto day = p.uint<uint8_t>(2, 31);
  const auto month = p.uint<uint8_t>(3, 12);
  const auto year = p.uint<int16_t>(4, 9999);
  if (day && month && year) {
    if (*day < 1 || *month < 1 || *year < 1980) p.fail(*day < 1 ? 2 : *month < 1 ? 3 : 4, "date out of range");
    else z.date = Date{*year, *month, *day};
  }
  const std::string_view zh = p.raw(5);
  if (!zh.empty() && !p.failed()) {
    const bool neg = zh[0] == '-';
    uint64_t v = 0;
    if (!parse_uint(zh.substr(zh[0] == '-' || zh[0] == '+' ? 1 : 0), 14, v)) p.fail(5, "zone hours out of range");
    else z.zone_hours = static_cast<int8_t>(neg ? -static_cast<int>(v) : static_cast<int>(v));
  }
  z.zone_minutes = p.uint<uint8_t>(6, 59);
  return z;
}

Gst decode_gst(Parser& p) {
  Gst g;
  g.time = p.time(1);
  g.rms_m = p.number(2, 0.0, 1e9);
  g.sigma_major_m = p.number(3, 0.0, 1e9);
  g.sigma_minor_m = p.number(4, 0.0, 1e9);
  g.orient_deg = p.number(5, -360.0, 360.0);
  g.sigma_lat_m = p.number(6, 0.0, 1e9);
  g.sigma_lon_m = p.number(7, 0.0, 1e9);
  g.sigma_alt_m = p.number(8, 0.0, 1e9);
  return g;
}

Gns decode_gns(Parser& p) {
  Gns g;
  g.time = p.time(1);
  g.lat_deg = p.angle(2, true);
  g.lon_deg = p.angle(4, false);
  const std::string_view mode = p.raw(6);
  if (mode.size() > g.mode.size()) {
    p.fail(6, "mode indicator too long");
  } else {
    for (char c : mode) {
      if (std::string_view("NADPRFEMS").find(c) == std::string_view::npos) {
        p.fail(6, "unexpected mode indicator");
        break;
      }
      g.mode[g.mode_len++] = c;
    }
  }
  g.satellites = p.uint<uint8_t>(7, 255);
  g.hdop = p.number(8, 0.0, 1e4);
  g.alt_msl_m = p.number(9, -1e5, 1e8);
  g.geoid_sep_m = p.number(10, -1e4, 1e4);
  g.dgps_age_s = p.number(11, 0.0, 1e9);
  g.dgps_station = p.uint<uint16_t>(12, 65535);
  g.nav_status = p.letter(13, "SCUV");
  return g;
}

/// Trimble height field: "EHT" or "GHT" directly followed by a signed number.
void trimble_height(Parser& p, size_t i, std::optional<double>& value, std::optional<TrimbleHeight>* kind,
                    bool ellipsoidal_only) {
  const std::string_view s = p.raw(i);
  if (s.empty() || p.failed()) return;
  TrimbleHeight k{};
  if (s.substr(0, 3) == "EHT") k = TrimbleHeight::Ellipsoidal;
  else if (s.substr(0, 3) == "GHT" && !ellipsoidal_only) k = TrimbleHeight::Geoid;
  else return p.fail(i, ellipsoidal_only ? "height without EHT prefix" : "height without EHT/GHT prefix");
  double v = 0;
  if (!parse_number(s.substr(3), v) || v < -1e5 || v > 1e8) return p.fail(i, "height not a decimal number");
  value = v;
  if (kind) *kind = k;
}

Pjk decode_pjk(Parser& p) {
  // $PTNL,PJK,hhmmss.ss,mmddyy,northing,N,easting,E,quality,sats,dop,EHT|GHT<h>,M
  Pjk j;
  j.time = p.time(2);
  j.date = p.date6(3, true);
  j.grid_north_m = p.number(4);
  if (j.grid_north_m && p.raw(5) != "N") p.fail(5, "northing not followed by N");
  j.grid_east_m = p.number(6);
  if (j.grid_east_m && p.raw(7) != "E") p.fail(7, "easting not followed by E");
  j.quality = p.uint<uint8_t>(8, 99);
  j.satellites = p.uint<uint8_t>(9, 255);
  j.dop = p.number(10, 0.0, 1e4);
  trimble_height(p, 11, j.height_m, &j.height_kind, false);
  p.unit(12, 'M');
  return j;
}

Ggk decode_ggk(Parser& p) {
  // $PTNL,GGK,hhmmss.ss,mmddyy,llll.ll,a,yyyyy.yy,a,quality,sats,dop,EHT<h>,M
  Ggk g;
  g.time = p.time(2);
  g.date = p.date6(3, true);
  g.lat_deg = p.angle(4, true);
  g.lon_deg = p.angle(6, false);
  g.quality = p.uint<uint8_t>(8, 99);
  g.satellites = p.uint<uint8_t>(9, 255);
  g.dop = p.number(10, 0.0, 1e4);
  trimble_height(p, 11, g.height_ellipsoid_m, nullptr, true);
  p.unit(12, 'M');
  return g;
}

bool valid_address(std::string_view a) {
  if (a.size() < 2) return false;
  for (char c : a)
    if (!((c >= 'A' && c <= 'Z') || is_digit(c))) return false;
  return true;
}

}  // namespace

bool Gns::fix_valid() const {
  if (!lat_deg || !lon_deg) return false;
  for (uint8_t i = 0; i < mode_len; ++i)
    if (mode[i] != 'N') return true;
  return false;
}

std::string_view trimble_quality_name(uint8_t q) {
  static constexpr std::string_view names[] = {
      "not available", "autonomous", "RTK float", "RTK fix", "DGPS", "SBAS", "RTK float 3D network",
      "RTK fix 3D network", "RTK float 2D network", "RTK fix 2D network", "OmniSTAR HP/XP",
      "OmniSTAR VBS", "Location RTK", "beacon DGPS", "CenterPoint RTX", "xFill"};
  return q < std::size(names) ? names[q] : "unknown";
}

Decoded decode(std::string_view s) {
  Decoded d;
  while (!s.empty() && (s.back() == '\r' || s.back() == '\n')) s.remove_suffix(1);
  if (s.empty() || (s[0] != '$' && s[0] != '!')) {
    d.status = DecodeStatus::BadAddress;
    d.field = 0;
    d.reason = "no start character";
    return d;
  }
  s.remove_prefix(1);
  const size_t star = s.rfind('*');
  if (star != std::string_view::npos) s = s.substr(0, star);
  const Fields f(s);
  const std::string_view addr = f[0];
  if (!valid_address(addr)) {
    d.status = DecodeStatus::BadAddress;
    d.field = 0;
    d.reason = "address not 2+ upper-case letters/digits";
    return d;
  }
  if (addr[0] == 'P') {
    if (addr.size() < 4) {
      d.status = DecodeStatus::BadAddress;
      d.field = 0;
      d.reason = "proprietary address without 3-letter manufacturer";
      return d;
    }
    d.talker = addr.substr(0, 1);
    d.vendor = addr.substr(1, 3);
    d.type = addr.substr(4);
    if (d.vendor == "TNL" && d.type.empty()) d.type = f[1];
  } else {
    if (addr.size() != 5) {
      d.status = DecodeStatus::BadAddress;
      d.field = 0;
      d.reason = "address not talker (2) + type (3)";
      return d;
    }
    d.talker = addr.substr(0, 2);
    d.type = addr.substr(2);
  }

  Error e;
  Parser p(f, e);
  if (d.vendor.empty()) {
    if (d.type == "GGA") d.message = decode_gga(p);
    else if (d.type == "RMC") d.message = decode_rmc(p);
    else if (d.type == "ZDA") d.message = decode_zda(p);
    else if (d.type == "GST") d.message = decode_gst(p);
    else if (d.type == "GNS") d.message = decode_gns(p);
  } else if (d.vendor == "TNL") {
    if (d.type == "PJK") d.message = decode_pjk(p);
    else if (d.type == "GGK") d.message = decode_ggk(p);
  }
  if (e.reason) {
    d.status = DecodeStatus::BadField;
    d.field = e.field;
    d.reason = e.reason;
    d.message = Unsupported{};
  }
  return d;
}

std::optional<TimeOfDay> message_time(const Message& m) {
  return std::visit(
      [](const auto& x) -> std::optional<TimeOfDay> {
        if constexpr (requires { x.time; }) return x.time;
        else return std::nullopt;
      },
      m);
}

std::optional<Date> message_date(const Message& m) {
  return std::visit(
      [](const auto& x) -> std::optional<Date> {
        if constexpr (requires { x.date; }) return x.date;
        else return std::nullopt;
      },
      m);
}

}  // namespace trolley::nmea
