// UTC <-> GPS, leap seconds, GPS week, NMEA time fields. Expected values are published facts
// (GPS - UTC history, the GPS week rollovers of 1999 and 2019, GPS seconds of well-known dates),
// not output of this code.
#include <gtest/gtest.h>

#include "timing/utc.hpp"

using namespace trolley;
using namespace trolley::timing;

namespace {
constexpr int64_t kS = 1000000000;
GpsTime gps(const UtcDateTime& u, LeapStatus* st = nullptr) {
  auto g = gps_from_utc(u, st);
  EXPECT_TRUE(g.has_value());
  return g.value_or(GpsTime{});
}
}  // namespace

TEST(TimingUtc, CivilDaysKnownDates) {
  EXPECT_EQ(days_from_civil(1970, 1, 1), 0);
  EXPECT_EQ(days_from_civil(1980, 1, 6), 3657);   // GPS epoch = POSIX 315964800 s / 86400
  EXPECT_EQ(days_from_civil(2024, 6, 25), 19899);
  EXPECT_EQ(days_from_civil(2000, 3, 1) - days_from_civil(2000, 2, 28), 2);  // 2000 is a leap year
  EXPECT_EQ(days_from_civil(2100, 3, 1) - days_from_civil(2100, 2, 28), 1);  // 2100 is not
  int y, m, d;
  for (int64_t days = -1000; days < 60000; days += 37) {
    civil_from_days(days, y, m, d);
    EXPECT_EQ(days_from_civil(y, m, d), days);
  }
}

TEST(TimingUtc, LeapTableKnownOffsets) {
  // GPS - UTC published by USNO / IERS.
  struct Case { UtcDateTime u; int offset; };
  const Case cases[] = {
      {{1980, 1, 6, 0, 0, 0}, 0},      {{1981, 6, 30, 23, 59, 59 * kS}, 0}, {{1981, 7, 1, 0, 0, 0}, 1},
      {{1990, 6, 1, 0, 0, 0}, 6},      {{1999, 1, 1, 0, 0, 0}, 13},        {{2005, 12, 31, 12, 0, 0}, 13},
      {{2006, 1, 1, 0, 0, 0}, 14},     {{2012, 7, 1, 0, 0, 0}, 16},        {{2016, 12, 31, 23, 59, 59 * kS}, 17},
      {{2017, 1, 1, 0, 0, 0}, 18},     {{2026, 6, 1, 0, 0, 0}, 18},
  };
  for (const auto& c : cases) {
    const GpsTime g = gps(c.u);
    const int64_t naive =
        (days_from_civil(c.u.year, c.u.month, c.u.day) - days_from_civil(1980, 1, 6)) * 86400 + c.u.hour * 3600 +
        c.u.minute * 60;
    EXPECT_EQ(g.ns() - naive * kS - c.u.second_ns, c.offset * kS) << c.u.year << "-" << c.u.month;
  }
  EXPECT_EQ(leap_second_table().size(), 18u);
  EXPECT_EQ(leap_second_table().back().gps_minus_utc_s, 18);
}

TEST(TimingUtc, WellKnownGpsSeconds) {
  // 2017-01-01 00:00:00 UTC = GPS second 1167264018 (week 1930, Sunday, TOW 18 s).
  const GpsTime g = gps({2017, 1, 1, 0, 0, 0});
  EXPECT_EQ(g.ns(), 1167264018 * kS);
  const auto wt = gps_week_tow(g);
  EXPECT_EQ(wt.week, 1930);
  EXPECT_EQ(wt.tow, Duration::from_s(18));
  EXPECT_EQ(gps_from_week_tow(1930, Duration::from_s(18)), g);
  // The 10-bit week rollovers: week 1024 began 1999-08-21 23:59:47 UTC, week 2048 began
  // 2019-04-06 23:59:42 UTC.
  EXPECT_EQ(gps_week_tow(gps({1999, 8, 21, 23, 59, 47 * kS})).week, 1024);
  EXPECT_EQ(gps_week_tow(gps({1999, 8, 21, 23, 59, 47 * kS})).tow, Duration{});
  EXPECT_EQ(gps_week_tow(gps({1999, 8, 21, 23, 59, 46 * kS})).week, 1023);
  EXPECT_EQ(gps_week_tow(gps({2019, 4, 6, 23, 59, 42 * kS})).week, 2048);
  EXPECT_EQ(gps_week_tow(gps({2019, 4, 6, 23, 59, 42 * kS})).tow, Duration{});
  EXPECT_EQ(gps_week_tow(gps({2019, 4, 6, 23, 59, 41 * kS + 999999999})).week, 2047);
}

TEST(TimingUtc, InsertedLeapSecond) {
  LeapStatus st{};
  const GpsTime before = gps({2016, 12, 31, 23, 59, 59 * kS});
  const GpsTime leap = gps({2016, 12, 31, 23, 59, 60 * kS + 500000000}, &st);
  const GpsTime after = gps({2017, 1, 1, 0, 0, 0});
  EXPECT_EQ(st, LeapStatus::InLeapSecond);
  EXPECT_EQ(leap - before, Duration::from_ms(1500));
  EXPECT_EQ(after - before, Duration::from_s(2));  // the UTC minute had 61 seconds
  const UtcDateTime back = utc_from_gps(leap, &st);
  EXPECT_EQ(st, LeapStatus::InLeapSecond);
  EXPECT_EQ(back, (UtcDateTime{2016, 12, 31, 23, 59, 60 * kS + 500000000}));
  EXPECT_EQ(utc_from_gps(after), (UtcDateTime{2017, 1, 1, 0, 0, 0}));
  // 23:59:60 on a day without a leap second does not exist.
  EXPECT_FALSE(gps_from_utc({2017, 12, 31, 23, 59, 60 * kS}).has_value());
  EXPECT_FALSE(gps_from_utc({2016, 12, 31, 23, 58, 60 * kS}).has_value());
}

TEST(TimingUtc, InvalidDatesRejected) {
  EXPECT_FALSE(gps_from_utc({2017, 2, 29, 0, 0, 0}).has_value());
  EXPECT_FALSE(gps_from_utc({2017, 4, 31, 0, 0, 0}).has_value());
  EXPECT_FALSE(gps_from_utc({2017, 13, 1, 0, 0, 0}).has_value());
  EXPECT_FALSE(gps_from_utc({2017, 1, 1, 24, 0, 0}).has_value());
  EXPECT_FALSE(gps_from_utc({1980, 1, 5, 23, 0, 0}).has_value());
  EXPECT_TRUE(gps_from_utc({2016, 2, 29, 0, 0, 0}).has_value());
}

TEST(TimingUtc, PastValidityIsReported) {
  LeapStatus st{};
  ASSERT_TRUE(gps_from_utc({2026, 12, 28, 23, 59, 59 * kS}, &st));
  EXPECT_EQ(st, LeapStatus::Known);
  ASSERT_TRUE(gps_from_utc({2026, 12, 29, 0, 0, 0}, &st));
  EXPECT_EQ(st, LeapStatus::PastValidity);
  (void)utc_from_gps(gps({2027, 3, 1, 0, 0, 0}), &st);
  EXPECT_EQ(st, LeapStatus::PastValidity);
}

TEST(TimingUtc, RoundTripUtcGpsUnix) {
  for (int64_t s = 0; s < 1500000000; s += 7777777) {
    const GpsTime g = GpsTime::from_ns(s * kS + 123456789);
    LeapStatus st{};
    const UtcDateTime u = utc_from_gps(g, &st);
    if (st == LeapStatus::InLeapSecond) continue;
    EXPECT_EQ(gps_from_utc(u).value_or(GpsTime{}), g);
    EXPECT_EQ(gps_from_unix(unix_from_gps(g)), g);
  }
  // POSIX 1483228800 = 2017-01-01 00:00:00 UTC.
  EXPECT_EQ(gps_from_unix(UnixTime::from_ns(1483228800 * kS)).ns(), 1167264018 * kS);
  EXPECT_EQ(unix_from_gps(GpsTime::from_ns(1167264018 * kS)).ns(), 1483228800 * kS);
}

TEST(TimingNmeaTime, TimeOfDayParsing) {
  auto t = parse_nmea_time_of_day("123519.25");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->hour, 12);
  EXPECT_EQ(t->minute, 35);
  EXPECT_EQ(t->second_ns, 19 * kS + 250000000);
  EXPECT_EQ(parse_nmea_time_of_day("000000")->second_ns, 0);
  EXPECT_EQ(parse_nmea_time_of_day("235959.123456789012")->second_ns, 59 * kS + 123456789);
  EXPECT_FALSE(parse_nmea_time_of_day("246000"));
  EXPECT_FALSE(parse_nmea_time_of_day("12351"));
  EXPECT_FALSE(parse_nmea_time_of_day("1235a9.00"));
  EXPECT_FALSE(parse_nmea_time_of_day("123519,00"));
  EXPECT_FALSE(parse_nmea_time_of_day("123519.0x"));
  EXPECT_FALSE(parse_nmea_time_of_day(""));
}

TEST(TimingNmeaTime, DateFieldOrders) {
  auto d = parse_nmea_date("250624");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->year, 2024);
  EXPECT_EQ(d->month, 6);
  EXPECT_EQ(d->day, 25);
  // Trimble PJK/GGK: mmddyy. "081796" = 17 Aug 1996.
  d = parse_nmea_date("081796", true);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->year, 1996);
  EXPECT_EQ(d->month, 8);
  EXPECT_EQ(d->day, 17);
  EXPECT_FALSE(parse_nmea_date("081796"));  // month 17 as ddmmyy
  EXPECT_FALSE(parse_nmea_date("290223"));  // 29 Feb 2023
  EXPECT_FALSE(parse_nmea_date("2506245"));
}

TEST(TimingNmeaTime, RmcAndZdaToGps) {
  const GpsTime ref = gps({2024, 6, 1, 0, 0, 0});
  NmeaTimeInfo info{};
  const auto rmc = gps_from_nmea("123519.50", "250624", &info, ref);
  ASSERT_TRUE(rmc);
  EXPECT_EQ(info.rollover_weeks_added, 0);
  EXPECT_EQ(*rmc, gps({2024, 6, 25, 12, 35, 19 * kS + 500000000}));
  const auto zda = gps_from_nmea("123519.50", 25, 6, 2024, &info, ref);
  ASSERT_TRUE(zda);
  EXPECT_EQ(*zda, *rmc);
  // Across midnight: consecutive seconds differ by exactly one second.
  const auto a = gps_from_nmea("235959.00", "301224", nullptr, ref);
  const auto b = gps_from_nmea("000000.00", "311224", nullptr, ref);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(*b - *a, Duration::from_s(1));
  // Across the GPS week boundary (Saturday/Sunday midnight GPS = 23:59:42 UTC in 2019..).
  const auto w0 = gps_from_nmea("235941.00", "060419", nullptr, ref);
  const auto w1 = gps_from_nmea("235942.00", "060419", nullptr, ref);
  ASSERT_TRUE(w0 && w1);
  EXPECT_EQ(gps_week_tow(*w0).week, 2047);
  EXPECT_EQ(gps_week_tow(*w1).week, 2048);
  EXPECT_EQ(gps_week_tow(*w1).tow, Duration{});
}

TEST(TimingNmeaTime, WeekRolloverGuardSnapsToReference) {
  // A receiver with the 10-bit week bug reports 2024-06-25 as 2004-11-09 (1024 weeks = 7168 days
  // earlier). The guard restores the true date, and the leap offset of 2024 (18 s, not 13 s).
  const GpsTime ref = gps({2024, 1, 1, 0, 0, 0});
  NmeaTimeInfo info{};
  const auto g = gps_from_nmea("101010.00", "091104", &info, ref);
  ASSERT_TRUE(g);
  EXPECT_EQ(info.rollover_weeks_added, 1024);
  EXPECT_EQ(*g, gps({2024, 6, 25, 10, 10, 10 * kS}));
  // A plausible date stays as it is.
  const auto h = gps_from_nmea("101010.00", 25, 6, 2024, &info, ref);
  ASSERT_TRUE(h);
  EXPECT_EQ(info.rollover_weeks_added, 0);
  EXPECT_EQ(*h, *g);
  // With the build date as reference, a date of this decade is kept.
  const auto k = gps_from_nmea("000000", 1, 1, 2025, &info);
  ASSERT_TRUE(k);
  EXPECT_EQ(info.rollover_weeks_added, 0);
  EXPECT_LT(std::llabs((build_reference_gps() - *k).ns()), 512 * kSecondsPerWeek * kS);
}

TEST(TimingNmeaTime, TimeOfDayOnlyNearestToReference) {
  // GGA right after midnight, reference (last model time) just before it.
  const GpsTime ref = gps({2024, 6, 25, 23, 59, 59 * kS + 500000000});
  NmeaTimeInfo info{};
  auto g = gps_from_time_of_day("000000.20", ref, &info);
  ASSERT_TRUE(g);
  EXPECT_EQ(*g, gps({2024, 6, 26, 0, 0, 200000000}));
  // And the other way round: a late sentence read just after midnight.
  g = gps_from_time_of_day("235959.90", gps({2024, 6, 26, 0, 0, 100000000}));
  ASSERT_TRUE(g);
  EXPECT_EQ(*g, gps({2024, 6, 25, 23, 59, 59 * kS + 900000000}));
  // Same day.
  g = gps_from_time_of_day("120000", gps({2024, 6, 25, 11, 0, 0}));
  ASSERT_TRUE(g);
  EXPECT_EQ(*g, gps({2024, 6, 25, 12, 0, 0}));
  EXPECT_FALSE(gps_from_time_of_day("xx", ref));
}
