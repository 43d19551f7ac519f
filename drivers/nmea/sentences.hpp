#pragma once
// NMEA 0183 sentence decoders: GGA, RMC, ZDA, GST, GNS (any talker: GP, GN, GL, GA, GB, BD, ...)
// and Trimble's proprietary $PTNL,PJK and $PTNL,GGK.
//
// Pure codec: input is one framed sentence (see framer.hpp: "$..." up to the checksum digits),
// output typed values; no allocation, never throws. An empty field is "absent" (std::optional
// without value), never zero. A non-empty field that does not parse makes the whole sentence a
// decode error with the field index and a static reason text.
//
// Time stays in UTC as the sentence gives it (date, time of day); conversion to GpsTime is done
// by the driver with timing/utc.hpp. Dates:
//  - RMC: ddmmyy; ZDA: dd, mm, yyyy fields;
//  - PTNL,PJK and PTNL,GGK: **mmddyy**, as Trimble's documentation of these sentences specifies
//    ("UTC date of position fix, mmddyy"), e.g. GGK ...,051910,... = 2010-05-19 and PJK
//    ...,081796,... = 1996-08-17 (no 17th month, so the order cannot be ddmmyy there).
//  Two-digit years map to 1980..2079 (GPS did not exist before 1980); the GPS week-rollover
//  guard in timing/utc.hpp corrects receivers with the 1024-week bug.
//
// Units are in the names: _deg (WGS-84 geodetic degrees, north / east positive), _m (metres),
// _kn (knots), _s (seconds). Grid coordinates of PJK are in the receiver's configured projection.
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>
#include <variant>

namespace trolley::nmea {

/// UTC time of day as written in the sentence (hhmmss[.sss...], any number of fraction digits,
/// resolution 1 ns; second 60 is accepted for a leap second).
struct TimeOfDay {
  uint8_t hour = 0;
  uint8_t minute = 0;
  int64_t second_ns = 0;  ///< ns into the minute, [0, 61e9)
  int64_t ns_of_day() const { return (int64_t{hour} * 3600 + int64_t{minute} * 60) * 1000000000 + second_ns; }
  friend bool operator==(const TimeOfDay&, const TimeOfDay&) = default;
};

/// A UTC calendar date, full year.
struct Date {
  int16_t year = 0;
  uint8_t month = 0;  ///< 1..12
  uint8_t day = 0;    ///< 1..31
  friend bool operator==(const Date&, const Date&) = default;
};

/// GGA: fix data. `quality`: 0 invalid, 1 GPS/SPS, 2 DGPS, 3 PPS, 4 RTK fixed, 5 RTK float,
/// 6 dead reckoning, 7 manual, 8 simulator.
struct Gga {
  std::optional<TimeOfDay> time;
  std::optional<double> lat_deg, lon_deg;
  std::optional<uint8_t> quality;
  std::optional<uint8_t> satellites;       ///< satellites used
  std::optional<double> hdop;
  std::optional<double> alt_msl_m;         ///< antenna height above mean sea level (geoid)
  std::optional<double> geoid_sep_m;       ///< geoid above WGS-84 ellipsoid; h = alt_msl + sep
  std::optional<double> dgps_age_s;
  std::optional<uint16_t> dgps_station;
  /// True when the receiver claims a position (quality > 0 and lat/lon present).
  bool fix_valid() const { return quality.value_or(0) > 0 && lat_deg && lon_deg; }
};

/// RMC: recommended minimum. `status` 'A' valid, 'V' warning; `mode` (NMEA 2.3+) A autonomous,
/// D differential, E estimated, F float RTK, M manual, N not valid, P precise, R RTK, S simulator.
struct Rmc {
  std::optional<TimeOfDay> time;
  std::optional<char> status;
  std::optional<double> lat_deg, lon_deg;
  std::optional<double> speed_kn;           ///< speed over ground, knots
  std::optional<double> course_true_deg;    ///< course over ground, true north
  std::optional<Date> date;                 ///< ddmmyy field
  std::optional<double> magvar_deg;         ///< magnetic variation, east positive
  std::optional<char> mode;
  std::optional<char> nav_status;           ///< NMEA 4.1 navigational status
  bool fix_valid() const { return status == 'A' && mode.value_or('A') != 'N' && lat_deg && lon_deg; }
};

/// ZDA: time and date. Local zone = UTC + zone_hours:zone_minutes (informational).
struct Zda {
  std::optional<TimeOfDay> time;
  std::optional<Date> date;                 ///< from the day, month, year fields (all three needed)
  std::optional<int8_t> zone_hours;
  std::optional<uint8_t> zone_minutes;
};

/// GST: pseudorange error statistics, 1-sigma, metres (orientation in degrees from true north).
struct Gst {
  std::optional<TimeOfDay> time;
  std::optional<double> rms_m;              ///< RMS of the pseudorange residuals
  std::optional<double> sigma_major_m, sigma_minor_m;
  std::optional<double> orient_deg;         ///< of the semi-major axis
  std::optional<double> sigma_lat_m, sigma_lon_m, sigma_alt_m;
};

/// GNS: multi-constellation fix data. `mode` has one character per constellation (GPS,
/// GLONASS, Galileo, BeiDou, ...): N no fix, A autonomous, D differential, P precise, R RTK,
/// F float RTK, E estimated, M manual, S simulator.
struct Gns {
  std::optional<TimeOfDay> time;
  std::optional<double> lat_deg, lon_deg;
  std::array<char, 8> mode{};               ///< NUL-padded; mode_len characters
  uint8_t mode_len = 0;
  std::optional<uint8_t> satellites;
  std::optional<double> hdop;
  std::optional<double> alt_msl_m;
  std::optional<double> geoid_sep_m;
  std::optional<double> dgps_age_s;
  std::optional<uint16_t> dgps_station;
  std::optional<char> nav_status;
  std::string_view mode_text() const { return {mode.data(), mode_len}; }
  /// True when any constellation reports a fix (mode other than 'N') and lat/lon are present.
  bool fix_valid() const;
};

/// Trimble position quality of PTNL,GGK and PTNL,PJK (Trimble's documentation): 0 not
/// available, 1 autonomous, 2 RTK float, 3 RTK fix, 4 DGPS, 5 SBAS, 6 RTK float 3D network,
/// 7 RTK fix 3D network, 8 RTK float 2D network, 9 RTK fix 2D network, 10 OmniSTAR HP/XP,
/// 11 OmniSTAR VBS, 12 Location RTK, 13 beacon DGPS, 14 CenterPoint RTX, 15 xFill.
/// Returns "unknown" for other codes.
std::string_view trimble_quality_name(uint8_t q);

/// Which height a Trimble sentence carries: EHT = ellipsoidal height (above WGS-84), GHT = geoid
/// (orthometric) height.
enum class TrimbleHeight : uint8_t { Ellipsoidal, Geoid };

/// $PTNL,PJK: local grid coordinates (the receiver's projection, metres).
struct Pjk {
  std::optional<TimeOfDay> time;
  std::optional<Date> date;                 ///< mmddyy field (see header comment)
  std::optional<double> grid_north_m;       ///< northing, signed as written ('N' field)
  std::optional<double> grid_east_m;        ///< easting
  std::optional<uint8_t> quality;           ///< trimble_quality_name()
  std::optional<uint8_t> satellites;
  std::optional<double> dop;                ///< DOP of the fix
  std::optional<double> height_m;           ///< EHT or GHT, see height_kind
  std::optional<TrimbleHeight> height_kind;
  bool fix_valid() const { return quality.value_or(0) > 0 && grid_north_m && grid_east_m; }
};

/// $PTNL,GGK: time, position, quality, DOP, ellipsoidal height.
struct Ggk {
  std::optional<TimeOfDay> time;
  std::optional<Date> date;                 ///< mmddyy field (see header comment)
  std::optional<double> lat_deg, lon_deg;
  std::optional<uint8_t> quality;           ///< trimble_quality_name()
  std::optional<uint8_t> satellites;
  std::optional<double> dop;
  std::optional<double> height_ellipsoid_m; ///< "EHT" field, above the WGS-84 ellipsoid
  bool fix_valid() const { return quality.value_or(0) > 0 && lat_deg && lon_deg; }
};

/// A sentence of a type this decoder does not interpret (GSV, VTG, PSTI, ...): framed, checked,
/// but no fields.
struct Unsupported {};

using Message = std::variant<Unsupported, Gga, Rmc, Zda, Gst, Gns, Pjk, Ggk>;

enum class DecodeStatus : uint8_t {
  Ok = 0,          ///< decoded (or Unsupported type, framed correctly)
  BadAddress,      ///< not "$" + address: no talker/type recognisable
  BadField,        ///< a non-empty field did not parse or is out of range (see field, reason)
};

/// Result of decode(). Views point into the decoded text.
struct Decoded {
  DecodeStatus status = DecodeStatus::Ok;
  /// Talker ("GP", "GN", "BD", ...); "P" for proprietary sentences.
  std::string_view talker;
  /// Sentence type: "GGA", "RMC", ...; for $PTNL the sub-type ("PJK", "GGK", ...); empty for
  /// other proprietary sentences.
  std::string_view type;
  /// Proprietary manufacturer code ("TNL", "STI", ...); empty for standard sentences.
  std::string_view vendor;
  Message message;
  int field = -1;                 ///< index of the offending field (address = 0) on BadField
  const char* reason = "";        ///< static text on error, "" when Ok
  bool ok() const { return status == DecodeStatus::Ok; }
  bool supported() const { return !std::holds_alternative<Unsupported>(message); }
};

/// Decodes a framed sentence: "$" + address + fields, optionally followed by "*hh" (ignored here;
/// the framer checks it) and CR / LF. Does not judge trust: the caller combines this with the
/// framer's status.
Decoded decode(std::string_view sentence);

/// Time of day of a decoded message, if it carries one.
std::optional<TimeOfDay> message_time(const Message& m);
/// Date of a decoded message, if it carries one (RMC, ZDA, PJK, GGK).
std::optional<Date> message_date(const Message& m);

}  // namespace trolley::nmea
