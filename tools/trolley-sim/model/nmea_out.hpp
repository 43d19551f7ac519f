#pragma once
// NMEA 0183 sentence encoding for the simulated receiver (the simulator's own encoder, not
// drivers/nmea): GGA, RMC, ZDA, GST and Trimble $PTNL,PJK. Each function returns one complete
// sentence "$...*HH\r\n" with the XOR checksum of the characters between '$' and '*'.
#include <cstdint>
#include <string>
#include <string_view>

namespace trolley::sim {

/// UTC broken down from a GPS time (GPS - leap seconds).
struct UtcTime {
  int year = 1980, month = 1, day = 6, hour = 0, minute = 0;
  double second = 0;  ///< with fraction
};
UtcTime utc_from_gps_ns(int64_t gps_ns, int leap_seconds);

/// XOR of the bytes of `body` (the part between '$' and '*').
uint8_t nmea_checksum(std::string_view body);
/// "$" + body + "*HH\r\n".
std::string nmea_sentence(std::string_view body);

struct FixReport {
  UtcTime utc;
  bool valid = true;
  double lat_deg = 0, lon_deg = 0;
  double alt_msl_m = 0, geoid_sep_m = 0;
  int quality = 4;          ///< GGA: 0 invalid, 1 single, 2 DGPS, 4 RTK fixed, 5 RTK float
  int satellites = 12;
  double hdop = 0.9, pdop = 1.6;
  double speed_m_s = 0, course_deg = 0;
  double sigma_lat_m = 0.006, sigma_lon_m = 0.006, sigma_alt_m = 0.015;  ///< GST
  double grid_N_m = 0, grid_E_m = 0, ellipsoidal_h_m = 0;                ///< PJK
  double age_s = 1.0;       ///< differential age
  int ref_station = 1;
};

std::string encode_gga(const FixReport& f);
std::string encode_rmc(const FixReport& f);
std::string encode_zda(const FixReport& f);
std::string encode_gst(const FixReport& f);
/// Trimble PJK; quality: 0 invalid, 1 autonomous, 2 RTK float, 3 RTK fixed, 4 DGPS.
std::string encode_pjk(const FixReport& f);

}  // namespace trolley::sim
