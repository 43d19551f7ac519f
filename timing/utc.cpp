#include "timing/utc.hpp"

#include <array>
#include <cstdlib>

namespace trolley::timing {
namespace {

constexpr int64_t kNsPerS = 1000000000;
constexpr int64_t kSecondsPerDay = 86400;

// Every leap second since the GPS epoch (IERS Bulletin C history). GPS - UTC after it.
constexpr std::array<LeapSecond, 18> kLeaps{{
    {1981, 7, 1},  {1982, 7, 2},  {1983, 7, 3},  {1985, 7, 4},  {1988, 1, 5},  {1990, 1, 6},
    {1991, 1, 7},  {1992, 7, 8},  {1993, 7, 9},  {1994, 7, 10}, {1996, 1, 11}, {1997, 7, 12},
    {1999, 1, 13}, {2006, 1, 14}, {2009, 1, 15}, {2012, 7, 16}, {2015, 7, 17}, {2017, 1, 18},
}};

const int64_t kGpsEpochDays = days_from_civil(1980, 1, 6);

int64_t utc_count_of_day(int year, int month, int day) {
  return (days_from_civil(year, month, day) - kGpsEpochDays) * kSecondsPerDay;
}
// utc_count of the first second after the validity date.
int64_t validity_end_count() {
  return utc_count_of_day(kLeapTableValidYear, kLeapTableValidMonth, kLeapTableValidDay) + kSecondsPerDay;
}
int64_t leap_count(const LeapSecond& l) { return utc_count_of_day(l.year, l.month, 1); }

bool is_leap_year(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }
int days_in_month(int y, int m) {
  static constexpr int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return m == 2 && is_leap_year(y) ? 29 : kDays[m - 1];
}

int64_t floor_div(int64_t a, int64_t b) {
  int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

// Parses exactly n decimal digits.
std::optional<int> digits(std::string_view s, size_t pos, size_t n) {
  if (pos + n > s.size()) return std::nullopt;
  int v = 0;
  for (size_t i = pos; i < pos + n; ++i) {
    const char c = s[i];
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + (c - '0');
  }
  return v;
}

int month_from_name(std::string_view m) {
  static constexpr std::string_view kNames[12] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                                  "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};
  for (int i = 0; i < 12; ++i)
    if (m == kNames[i]) return i + 1;
  return 1;
}

}  // namespace

std::span<const LeapSecond> leap_second_table() { return kLeaps; }

// Days since 1970-01-01 of a proleptic Gregorian date: count in 400-year eras starting 1 March
// so that the leap day is the last day of the (shifted) year.
int64_t days_from_civil(int year, int month, int day) {
  const int64_t y = static_cast<int64_t>(year) - (month <= 2 ? 1 : 0);
  const int64_t era = floor_div(y, 400);
  const int64_t yoe = y - era * 400;                                      // [0, 399]
  const int64_t mp = (month + 9) % 12;                                    // March = 0
  const int64_t doy = (153 * mp + 2) / 5 + day - 1;                       // [0, 365]
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;              // [0, 146096]
  return era * 146097 + doe - 719468;                                     // 719468: 0000-03-01 -> 1970-01-01
}

void civil_from_days(int64_t days, int& year, int& month, int& day) {
  const int64_t z = days + 719468;
  const int64_t era = floor_div(z, 146097);
  const int64_t doe = z - era * 146097;
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const int64_t mp = (5 * doy + 2) / 153;
  day = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  month = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  year = static_cast<int>(yoe + era * 400 + (month <= 2 ? 1 : 0));
}

int gps_minus_utc_at_utc(int64_t utc_count_s) {
  int offset = 0;
  for (const auto& l : kLeaps) {
    if (utc_count_s >= leap_count(l)) offset = l.gps_minus_utc_s;
    else break;
  }
  return offset;
}

std::optional<GpsTime> gps_from_utc(const UtcDateTime& u, LeapStatus* status) {
  if (u.month < 1 || u.month > 12 || u.day < 1 || u.day > days_in_month(u.year, u.month) || u.hour < 0 ||
      u.hour > 23 || u.minute < 0 || u.minute > 59 || u.second_ns < 0 || u.second_ns >= 61 * kNsPerS)
    return std::nullopt;
  const int64_t day_count = utc_count_of_day(u.year, u.month, u.day);
  if (day_count < 0) return std::nullopt;
  const int64_t whole_s = u.second_ns / kNsPerS;
  const int64_t frac_ns = u.second_ns % kNsPerS;
  int64_t count = day_count + u.hour * 3600 + u.minute * 60 + whole_s;
  LeapStatus st = LeapStatus::Known;
  int offset = 0;
  if (whole_s == 60) {
    // Only 23:59:60 of a day followed by a table entry exists.
    const int64_t next_midnight = day_count + kSecondsPerDay;
    bool found = false;
    for (const auto& l : kLeaps) found = found || leap_count(l) == next_midnight;
    if (u.hour != 23 || u.minute != 59 || !found) return std::nullopt;
    offset = gps_minus_utc_at_utc(next_midnight - 1);
    // count == next_midnight; GPS = next_midnight + old offset (one second before new offset).
    st = LeapStatus::InLeapSecond;
  } else {
    offset = gps_minus_utc_at_utc(count);
    if (count >= validity_end_count()) st = LeapStatus::PastValidity;
  }
  if (status) *status = st;
  return GpsTime::from_ns((count + offset) * kNsPerS + frac_ns);
}

UtcDateTime utc_from_gps(GpsTime t, LeapStatus* status) {
  const int64_t gps_s = floor_div(t.ns(), kNsPerS);
  const int64_t frac_ns = t.ns() - gps_s * kNsPerS;
  int offset = 0;
  bool in_leap = false;
  for (const auto& l : kLeaps) {
    const int64_t leap_end = leap_count(l) + l.gps_minus_utc_s;  // GPS second of the new midnight
    if (gps_s >= leap_end) {
      offset = l.gps_minus_utc_s;
    } else {
      in_leap = gps_s == leap_end - 1;
      break;
    }
  }
  UtcDateTime u;
  int64_t count = gps_s - offset;  // in a leap second: == the next midnight
  if (in_leap) count -= 1;         // 23:59:59 ... then add the 60th second below
  const int64_t days = floor_div(count, kSecondsPerDay);
  const int64_t sod = count - days * kSecondsPerDay;
  civil_from_days(days + kGpsEpochDays, u.year, u.month, u.day);
  u.hour = static_cast<int>(sod / 3600);
  u.minute = static_cast<int>((sod % 3600) / 60);
  u.second_ns = (sod % 60 + (in_leap ? 1 : 0)) * kNsPerS + frac_ns;
  if (status)
    *status = in_leap ? LeapStatus::InLeapSecond
                      : (count >= validity_end_count() ? LeapStatus::PastValidity : LeapStatus::Known);
  return u;
}

GpsTime gps_from_unix(UnixTime t, LeapStatus* status) {
  const int64_t unix_s = floor_div(t.ns(), kNsPerS);
  const int64_t count = unix_s - kGpsEpochUnixS;
  if (status) *status = count >= validity_end_count() ? LeapStatus::PastValidity : LeapStatus::Known;
  return GpsTime::from_ns(t.ns() + (gps_minus_utc_at_utc(count) - kGpsEpochUnixS) * kNsPerS);
}

UnixTime unix_from_gps(GpsTime t, LeapStatus* status) {
  LeapStatus st{};
  const UtcDateTime u = utc_from_gps(t, &st);
  if (status) *status = st;
  // POSIX repeats the leap second: 23:59:60.x is shown as the following 00:00:00.x.
  const int64_t count = utc_count_of_day(u.year, u.month, u.day) + u.hour * 3600 + u.minute * 60;
  return UnixTime::from_ns((count + kGpsEpochUnixS) * kNsPerS + u.second_ns);
}

GpsWeekTow gps_week_tow(GpsTime t) {
  const int64_t week_ns = kSecondsPerWeek * kNsPerS;
  const int64_t w = floor_div(t.ns(), week_ns);
  return {static_cast<int32_t>(w), Duration::from_ns(t.ns() - w * week_ns)};
}

GpsTime gps_from_week_tow(int32_t week, Duration tow) {
  return GpsTime::from_ns(static_cast<int64_t>(week) * kSecondsPerWeek * kNsPerS + tow.ns());
}

GpsTime build_reference_gps() {
  // __DATE__ is "Mmm dd yyyy" (day space-padded).
  static const GpsTime ref = [] {
    const std::string_view d = __DATE__;
    const int month = month_from_name(d.substr(0, 3));
    const int day = (d[4] == ' ' ? 0 : d[4] - '0') * 10 + (d[5] - '0');
    const int year = std::atoi(d.substr(7, 4).data());
    UtcDateTime u{year, month, day, 0, 0, 0};
    return gps_from_utc(u).value_or(GpsTime{});
  }();
  return ref;
}

std::optional<UtcDateTime> parse_nmea_time_of_day(std::string_view s) {
  const auto hh = digits(s, 0, 2), mm = digits(s, 2, 2), ss = digits(s, 4, 2);
  if (!hh || !mm || !ss || *hh > 23 || *mm > 59 || *ss > 60) return std::nullopt;
  int64_t frac_ns = 0;
  if (s.size() > 6) {
    if (s[6] != '.') return std::nullopt;
    int64_t scale = 100000000;
    for (size_t i = 7; i < s.size(); ++i) {
      const char c = s[i];
      if (c < '0' || c > '9') return std::nullopt;
      frac_ns += (c - '0') * scale;  // digits beyond ns resolution add 0
      scale /= 10;
    }
  }
  UtcDateTime u;
  u.hour = *hh;
  u.minute = *mm;
  u.second_ns = *ss * kNsPerS + frac_ns;
  return u;
}

std::optional<UtcDateTime> parse_nmea_date(std::string_view s, bool mmddyy) {
  if (s.size() != 6) return std::nullopt;
  const auto a = digits(s, 0, 2), b = digits(s, 2, 2), yy = digits(s, 4, 2);
  if (!a || !b || !yy) return std::nullopt;
  UtcDateTime u;
  u.day = mmddyy ? *b : *a;
  u.month = mmddyy ? *a : *b;
  u.year = *yy >= 80 ? 1900 + *yy : 2000 + *yy;
  if (u.month < 1 || u.month > 12 || u.day < 1 || u.day > days_in_month(u.year, u.month)) return std::nullopt;
  return u;
}

std::optional<GpsTime> gps_from_nmea(std::string_view hhmmss, int day, int month, int year, NmeaTimeInfo* info,
                                     std::optional<GpsTime> reference) {
  auto tod = parse_nmea_time_of_day(hhmmss);
  if (!tod || month < 1 || month > 12 || day < 1 || day > days_in_month(year, month)) return std::nullopt;
  // A rollover-bugged receiver shifts its UTC date by exactly 1024 weeks, so snap the date in the
  // UTC domain (whole days, weekday kept), then apply the leap table at the corrected date.
  const int64_t period_s = kRolloverWeeks * kSecondsPerWeek;
  const int64_t count = utc_count_of_day(year, month, day) + tod->hour * 3600 + tod->minute * 60;
  const int64_t ref_s = floor_div(reference.value_or(build_reference_gps()).ns(), kNsPerS);
  const int64_t k = floor_div(ref_s - count + period_s / 2, period_s);
  civil_from_days(days_from_civil(year, month, day) + k * kRolloverWeeks * 7, tod->year, tod->month, tod->day);
  LeapStatus st{};
  const auto g = gps_from_utc(*tod, &st);
  if (!g) return std::nullopt;
  if (info) *info = {st, static_cast<int32_t>(k * kRolloverWeeks)};
  return g;
}

std::optional<GpsTime> gps_from_nmea(std::string_view hhmmss, std::string_view ddmmyy, NmeaTimeInfo* info,
                                     std::optional<GpsTime> reference) {
  const auto date = parse_nmea_date(ddmmyy);
  if (!date) return std::nullopt;
  return gps_from_nmea(hhmmss, date->day, date->month, date->year, info, reference);
}

std::optional<GpsTime> gps_from_time_of_day(std::string_view hhmmss, GpsTime reference, NmeaTimeInfo* info) {
  auto tod = parse_nmea_time_of_day(hhmmss);
  if (!tod) return std::nullopt;
  const UtcDateTime ref = utc_from_gps(reference);
  const int64_t ref_days = days_from_civil(ref.year, ref.month, ref.day);
  std::optional<GpsTime> best;
  LeapStatus best_st{};
  for (int64_t dd = -1; dd <= 1; ++dd) {
    UtcDateTime c = *tod;
    civil_from_days(ref_days + dd, c.year, c.month, c.day);
    LeapStatus st{};
    const auto g = gps_from_utc(c, &st);
    if (!g) continue;
    if (!best || std::llabs((*g - reference).ns()) < std::llabs((*best - reference).ns())) {
      best = g;
      best_st = st;
    }
  }
  if (!best || std::llabs((*best - reference).ns()) > 12 * 3600 * kNsPerS + kNsPerS) return std::nullopt;
  if (info) *info = {best_st, 0};
  return best;
}

}  // namespace trolley::timing
