#include "tools/trolley-sim/model/nmea_out.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace trolley::sim {
namespace {

// Days since 1970-01-01 to civil date (H. Hinnant's algorithm, public domain description).
void civil_from_days(int64_t z, int& y, int& m, int& d) {
  z += 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const int64_t doe = z - era * 146097;
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const int64_t mp = (5 * doy + 2) / 153;
  d = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  y = static_cast<int>(yoe + era * 400 + (m <= 2 ? 1 : 0));
}

std::string hhmmss(const UtcTime& u) {
  char b[16];
  std::snprintf(b, sizeof b, "%02d%02d%05.2f", u.hour, u.minute, u.second);
  return b;
}

// ddmm.mmmmmmm / dddmm.mmmmmmm with hemisphere.
std::string angle(double deg, bool lat) {
  const char hemi = lat ? (deg >= 0 ? 'N' : 'S') : (deg >= 0 ? 'E' : 'W');
  deg = std::fabs(deg);
  int d = static_cast<int>(deg);
  double min = (deg - d) * 60.0;
  // Round to the printed precision first so that 59.99999999 does not print as 60.
  min = std::round(min * 1e7) / 1e7;
  if (min >= 60.0) {
    min -= 60.0;
    ++d;
  }
  char b[32];
  if (lat)
    std::snprintf(b, sizeof b, "%02d%010.7f,%c", d, min, hemi);
  else
    std::snprintf(b, sizeof b, "%03d%010.7f,%c", d, min, hemi);
  return b;
}

}  // namespace

UtcTime utc_from_gps_ns(int64_t gps_ns, int leap_seconds) {
  // GPS epoch 1980-01-06 is Unix 315964800; UTC = GPS - leap seconds.
  // Round to the centisecond NMEA prints so the fields never show 60.00 seconds.
  const int64_t cs = (gps_ns + 5000000) / 10000000 + (315964800LL - leap_seconds) * 100;
  const int64_t secs = cs / 100;
  const int64_t days = secs / 86400;
  const int64_t sod = secs % 86400;
  UtcTime u;
  civil_from_days(days, u.year, u.month, u.day);
  u.hour = static_cast<int>(sod / 3600);
  u.minute = static_cast<int>((sod % 3600) / 60);
  u.second = static_cast<double>(sod % 60) + static_cast<double>(cs % 100) / 100.0;
  return u;
}

uint8_t nmea_checksum(std::string_view body) {
  uint8_t c = 0;
  for (char ch : body) c ^= static_cast<uint8_t>(ch);
  return c;
}

std::string nmea_sentence(std::string_view body) {
  char tail[8];
  std::snprintf(tail, sizeof tail, "*%02X\r\n", nmea_checksum(body));
  std::string s;
  s.reserve(body.size() + 7);
  s += '$';
  s += body;
  s += tail;
  return s;
}

std::string encode_gga(const FixReport& f) {
  char b[200];
  if (!f.valid) {
    std::snprintf(b, sizeof b, "GPGGA,%s,,,,,0,%02d,,,,,,,", hhmmss(f.utc).c_str(), 0);
    return nmea_sentence(b);
  }
  std::snprintf(b, sizeof b, "GPGGA,%s,%s,%s,%d,%02d,%.1f,%.4f,M,%.4f,M,%.1f,%04d",
                hhmmss(f.utc).c_str(), angle(f.lat_deg, true).c_str(),
                angle(f.lon_deg, false).c_str(), f.quality, f.satellites, f.hdop, f.alt_msl_m,
                f.geoid_sep_m, f.age_s, f.ref_station);
  return nmea_sentence(b);
}

std::string encode_rmc(const FixReport& f) {
  char b[200];
  char date[8];
  std::snprintf(date, sizeof date, "%02d%02d%02d", f.utc.day, f.utc.month, f.utc.year % 100);
  if (!f.valid) {
    std::snprintf(b, sizeof b, "GPRMC,%s,V,,,,,,,%s,,,N", hhmmss(f.utc).c_str(), date);
    return nmea_sentence(b);
  }
  const char mode = f.quality == 4 ? 'R' : f.quality == 5 ? 'F' : f.quality == 2 ? 'D' : 'A';
  std::snprintf(b, sizeof b, "GPRMC,%s,A,%s,%s,%.3f,%.1f,%s,,,%c", hhmmss(f.utc).c_str(),
                angle(f.lat_deg, true).c_str(), angle(f.lon_deg, false).c_str(),
                f.speed_m_s / 0.514444, f.course_deg, date, mode);
  return nmea_sentence(b);
}

std::string encode_zda(const FixReport& f) {
  char b[80];
  std::snprintf(b, sizeof b, "GPZDA,%s,%02d,%02d,%04d,00,00", hhmmss(f.utc).c_str(), f.utc.day,
                f.utc.month, f.utc.year);
  return nmea_sentence(b);
}

std::string encode_gst(const FixReport& f) {
  char b[160];
  const double rms = std::sqrt(f.sigma_lat_m * f.sigma_lat_m + f.sigma_lon_m * f.sigma_lon_m +
                               f.sigma_alt_m * f.sigma_alt_m);
  std::snprintf(b, sizeof b, "GPGST,%s,%.3f,%.3f,%.3f,0.0,%.3f,%.3f,%.3f", hhmmss(f.utc).c_str(),
                rms, std::max(f.sigma_lat_m, f.sigma_lon_m),
                std::min(f.sigma_lat_m, f.sigma_lon_m), f.sigma_lat_m, f.sigma_lon_m,
                f.sigma_alt_m);
  return nmea_sentence(b);
}

std::string encode_pjk(const FixReport& f) {
  char b[200];
  const int q = !f.valid ? 0 : f.quality == 4 ? 3 : f.quality == 5 ? 2 : f.quality == 2 ? 4 : 1;
  std::snprintf(b, sizeof b, "PTNL,PJK,%s,%02d%02d%02d,%+.4f,N,%+.4f,E,%d,%02d,%.1f,EHT%+.4f,M",
                hhmmss(f.utc).c_str(), f.utc.month, f.utc.day, f.utc.year % 100, f.grid_N_m,
                f.grid_E_m, q, f.satellites, f.pdop, f.ellipsoidal_h_m);
  return nmea_sentence(b);
}

}  // namespace trolley::sim
