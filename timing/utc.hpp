#pragma once
// UTC at the edges of the system: the leap-second table, UTC <-> GPS, GPS week / time of week,
// and NMEA time fields (hhmmss.ss + date) -> GpsTime with a GPS week-rollover guard.
//
// GPS time runs without leap seconds from 1980-01-06 00:00:00 UTC (= GPS). UTC has been kept
// within 0.9 s of UT1 by inserting leap seconds (23:59:60), so GPS - UTC grows by one second at
// each of them: 0 s in 1980, 18 s since 2017-01-01. The table below lists every leap second
// since 1980 and the date up to which it is known to be complete (IERS Bulletin C). A time past
// that date is converted with the last known offset and REPORTED (LeapStatus::PastValidity):
// the caller decides whether to accept it; nothing here guesses a future leap second.
//
// Counts: `utc_count` below means seconds since 1980-01-06 00:00:00 UTC counting every UTC day
// as 86400 s (the POSIX convention, shifted to the GPS epoch). Then gps = utc_count + (GPS-UTC).
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "timing/time.hpp"

namespace trolley::timing {

/// A civil UTC date and time. second_ns is nanoseconds into the minute, [0, 61e9): 60 s and
/// above only during an inserted leap second (23:59:60 on a day that has one).
struct UtcDateTime {
  int year = 1980;
  int month = 1;   ///< 1..12
  int day = 6;     ///< 1..31
  int hour = 0;    ///< 0..23
  int minute = 0;  ///< 0..59
  int64_t second_ns = 0;
  friend bool operator==(const UtcDateTime&, const UtcDateTime&) = default;
};

/// One entry of the leap-second table: from UTC midnight starting `year-month-01`, GPS - UTC is
/// `gps_minus_utc_s` (the leap second was inserted as 23:59:60 of the day before).
struct LeapSecond {
  int year;
  int month;
  int gps_minus_utc_s;
};

/// All leap seconds since the GPS epoch (1981-07-01 .. 2017-01-01), oldest first.
std::span<const LeapSecond> leap_second_table();

/// The last UTC day (inclusive) for which the table is known complete: 2026-12-28 (IERS
/// Bulletin C: no leap second announced through at least 2026-12-28; this is also the expiry
/// date of the IERS leap-seconds.list issued with it). Extend table and date together.
inline constexpr int kLeapTableValidYear = 2026;
inline constexpr int kLeapTableValidMonth = 12;
inline constexpr int kLeapTableValidDay = 28;

/// How much to trust a UTC <-> GPS conversion.
enum class LeapStatus : uint8_t {
  Known = 0,         ///< inside the table's validity
  InLeapSecond = 1,  ///< the instant is an inserted leap second (UTC 23:59:60.x); exact
  PastValidity = 2,  ///< after the validity date: converted with the last known offset, unverified
};

/// GPS - UTC in seconds at a UTC instant (utc_count as defined above). During an inserted
/// leap second this is the offset before it.
int gps_minus_utc_at_utc(int64_t utc_count_s);

/// Days since 1970-01-01 of a proleptic Gregorian date (negative before). No validation.
int64_t days_from_civil(int year, int month, int day);
/// Inverse of days_from_civil().
void civil_from_days(int64_t days, int& year, int& month, int& day);

/// UTC -> GPS. nullopt for an invalid date/time (month 13, 31 April, second >= 60 on a day
/// without a leap second, a date before 1980-01-06, ...). `status` (optional) gets the
/// table status.
[[nodiscard]] std::optional<GpsTime> gps_from_utc(const UtcDateTime& utc, LeapStatus* status = nullptr);
/// GPS -> UTC (a GPS time inside an inserted leap second gives 23:59:60.x).
[[nodiscard]] UtcDateTime utc_from_gps(GpsTime t, LeapStatus* status = nullptr);

/// POSIX time (CLOCK_REALTIME when it is disciplined to UTC) <-> GPS, via the table. POSIX time
/// cannot represent the leap second itself: it repeats the second, so a UnixTime inside the
/// second after a leap maps to the GPS second after it (ambiguity of POSIX, not of this code).
[[nodiscard]] GpsTime gps_from_unix(UnixTime t, LeapStatus* status = nullptr);
[[nodiscard]] UnixTime unix_from_gps(GpsTime t, LeapStatus* status = nullptr);

/// GPS week number (continuous, not modulo 1024) and time of week.
struct GpsWeekTow {
  int32_t week = 0;
  Duration tow;  ///< [0, 604800 s)
};
inline constexpr int64_t kSecondsPerWeek = 604800;
/// 1024 weeks: the modulus of the legacy 10-bit week number (rollovers 1999-08-22, 2019-04-07).
inline constexpr int64_t kRolloverWeeks = 1024;
[[nodiscard]] GpsWeekTow gps_week_tow(GpsTime t);
[[nodiscard]] GpsTime gps_from_week_tow(int32_t week, Duration tow);

/// The week-rollover reference: GPS time at 00:00 UTC of the build date (__DATE__ of utc.cpp).
GpsTime build_reference_gps();

/// Result details of an NMEA time conversion.
struct NmeaTimeInfo {
  LeapStatus leap = LeapStatus::Known;
  /// Weeks added by the rollover guard (a multiple of 1024; 0 if the date was plausible).
  int32_t rollover_weeks_added = 0;
};

/// Parses an NMEA time of day `hhmmss[.s...]` (any number of fraction digits, ns resolution,
/// seconds 00..60). Returns hour, minute and second_ns in a UtcDateTime (date fields untouched).
[[nodiscard]] std::optional<UtcDateTime> parse_nmea_time_of_day(std::string_view hhmmss);

/// Parses a 6-digit date in `ddmmyy` (RMC) or, with mmddyy = true, `mmddyy` (Trimble PJK/GGK).
/// Two-digit years map to 1980..2079; the rollover guard corrects what that cannot.
[[nodiscard]] std::optional<UtcDateTime> parse_nmea_date(std::string_view digits, bool mmddyy = false);

/// NMEA time + full date (ZDA: day, month, four-digit year) -> GpsTime. The rollover guard moves
/// the instant by whole multiples of 1024 weeks to the one nearest `reference` (default: the
/// build date), which undoes the 10-bit week-number bug of older receivers.
[[nodiscard]] std::optional<GpsTime> gps_from_nmea(std::string_view hhmmss, int day, int month, int year,
                                                   NmeaTimeInfo* info = nullptr,
                                                   std::optional<GpsTime> reference = std::nullopt);
/// NMEA time + `ddmmyy` date field (RMC) -> GpsTime, as above.
[[nodiscard]] std::optional<GpsTime> gps_from_nmea(std::string_view hhmmss, std::string_view ddmmyy,
                                                   NmeaTimeInfo* info = nullptr,
                                                   std::optional<GpsTime> reference = std::nullopt);
/// Time-of-day-only sentences (GGA, GNS): the UTC date is taken as the one (reference's day,
/// the day before or after) that puts the result nearest to `reference` (e.g. the last full
/// date seen or the current model time), so midnight crossings are handled; nullopt if the
/// nearest candidate is more than 12 h away (cannot happen for a valid time) or on bad input.
[[nodiscard]] std::optional<GpsTime> gps_from_time_of_day(std::string_view hhmmss, GpsTime reference,
                                                          NmeaTimeInfo* info = nullptr);

/// The GPS epoch in POSIX seconds (1980-01-06 00:00:00 UTC).
inline constexpr int64_t kGpsEpochUnixS = 315964800;

}  // namespace trolley::timing
