// NMEA sentence decoders: Trimble PTNL values from the text of the pynmeagps fixture file
// (tests/data/external/trimble/trimble_nmea.log), absent fields, talkers, field errors.
// Expected values are read off the sentences by hand (degrees = dd + mm.mmmm / 60).
#include <gtest/gtest.h>

#include <sstream>

#include "drivers/nmea/framer.hpp"
#include "drivers/nmea/sentences.hpp"
#include "tests/unit/nmea/nmea_test_util.hpp"

using namespace trolley::nmea;
using trolley::nmea::test::read_file;

namespace {

std::vector<std::string> trimble_lines() {
  std::vector<std::string> out;
  std::istringstream in(read_file("tests/data/external/trimble/trimble_nmea.log"));
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.pop_back();
    if (!line.empty()) out.push_back(line);
  }
  return out;
}

std::string find_line(const std::string& prefix) {
  for (const auto& l : trimble_lines())
    if (l.rfind(prefix, 0) == 0) return l;
  ADD_FAILURE() << "no line starting with " << prefix;
  return "";
}

TimeOfDay tod(int h, int m, int64_t s_ns) {
  return TimeOfDay{static_cast<uint8_t>(h), static_cast<uint8_t>(m), s_ns};
}

}  // namespace

TEST(NmeaTrimble, AllLinesFrameWithValidChecksums) {
  const auto lines = trimble_lines();
  ASSERT_EQ(lines.size(), 21u);
  for (const auto& l : lines) {
    Framer f;
    int ok = 0;
    for (char c : l + "\r\n")
      if (f.push(c)) ok += f.frame().status == FrameStatus::Ok;
    EXPECT_EQ(ok, 1) << l;
    EXPECT_TRUE(decode(l).ok()) << l << ": " << decode(l).reason;
  }
}

TEST(NmeaTrimble, PjkWithGeoidHeight) {
  // $PTNL,PJK,202831.50,011112,+805083.350,N,+388997.346,E,10,09,1.5,GHT+25.478,M*77
  const std::string line = find_line("$PTNL,PJK,202831.50");
  const Decoded d = decode(line);
  ASSERT_TRUE(d.ok()) << d.reason;
  EXPECT_EQ(d.talker, "P");
  EXPECT_EQ(d.vendor, "TNL");
  EXPECT_EQ(d.type, "PJK");
  const auto* p = std::get_if<Pjk>(&d.message);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->time, tod(20, 28, 31'500'000'000));
  EXPECT_EQ(p->date, (Date{2012, 1, 11}));  // mmddyy: January 11, 2012
  EXPECT_DOUBLE_EQ(*p->grid_north_m, 805083.350);
  EXPECT_DOUBLE_EQ(*p->grid_east_m, 388997.346);
  EXPECT_EQ(p->quality, 10);
  EXPECT_EQ(trimble_quality_name(*p->quality), "OmniSTAR HP/XP");
  EXPECT_EQ(p->satellites, 9);
  EXPECT_DOUBLE_EQ(*p->dop, 1.5);
  EXPECT_DOUBLE_EQ(*p->height_m, 25.478);
  EXPECT_EQ(p->height_kind, TrimbleHeight::Geoid);
  EXPECT_TRUE(p->fix_valid());
}

TEST(NmeaTrimble, PjkDateIsMonthDayYear) {
  // $PTNL,PJK,010717.00,081796,+732646.511,N,+1731051.091,E,1,05,2.7,EHT+28.345,M*7A
  // "081796": as ddmmyy it would be month 17 (impossible); as mmddyy it is 1996-08-17.
  const std::string line = find_line("$PTNL,PJK,010717.00");
  const Decoded d = decode(line);
  ASSERT_TRUE(d.ok()) << d.reason;
  const auto& p = std::get<Pjk>(d.message);
  EXPECT_EQ(p.date, (Date{1996, 8, 17}));
  EXPECT_EQ(p.time, tod(1, 7, 17'000'000'000));
  EXPECT_DOUBLE_EQ(*p.grid_north_m, 732646.511);
  EXPECT_DOUBLE_EQ(*p.grid_east_m, 1731051.091);
  EXPECT_EQ(p.quality, 1);
  EXPECT_EQ(p.satellites, 5);
  EXPECT_DOUBLE_EQ(*p.dop, 2.7);
  EXPECT_DOUBLE_EQ(*p.height_m, 28.345);
  EXPECT_EQ(p.height_kind, TrimbleHeight::Ellipsoidal);
}

TEST(NmeaTrimble, Ggk) {
  // $PTNL,GGK,102939.00,051910,5000.97323841,N,00827.62010742,E,5,09,1.9,EHT150.790,M*73
  const std::string line = find_line("$PTNL,GGK");
  const Decoded d = decode(line);
  ASSERT_TRUE(d.ok()) << d.reason;
  EXPECT_EQ(d.type, "GGK");
  const auto& g = std::get<Ggk>(d.message);
  EXPECT_EQ(g.time, tod(10, 29, 39'000'000'000));
  EXPECT_EQ(g.date, (Date{2010, 5, 19}));  // mmddyy: May 19, 2010 (Trimble's documented example)
  EXPECT_NEAR(*g.lat_deg, 50.0 + 0.97323841 / 60.0, 1e-12);
  EXPECT_NEAR(*g.lon_deg, 8.0 + 27.62010742 / 60.0, 1e-12);
  EXPECT_EQ(g.quality, 5);
  EXPECT_EQ(trimble_quality_name(*g.quality), "SBAS");
  EXPECT_EQ(g.satellites, 9);
  EXPECT_DOUBLE_EQ(*g.dop, 1.9);
  EXPECT_DOUBLE_EQ(*g.height_ellipsoid_m, 150.790);
}

TEST(NmeaTrimble, OtherPtnlSentencesAreFramedButNotInterpreted) {
  for (const char* prefix : {"$PTNL,AVR", "$PTNL,BPQ", "$PTNL,EVT", "$PTNL,VHD", "$PASHR", "$PGPPADV"}) {
    const std::string line = find_line(prefix);
    const Decoded d = decode(line);
    EXPECT_TRUE(d.ok()) << prefix;
    EXPECT_FALSE(d.supported()) << prefix;
    EXPECT_EQ(d.talker, "P");
  }
  const std::string evt = find_line("$PTNL,EVT"), ashr = find_line("$PASHR");
  EXPECT_EQ(decode(evt).type, "EVT");
  EXPECT_EQ(decode(ashr).vendor, "ASH");
}

TEST(NmeaTrimble, GgkExtendedQualityAndEmptyFields) {
  // Quality 3 (RTK fix), DOP and height absent.
  const Decoded d = decode("$PTNL,GGK,102939.00,051910,5000.97323841,N,00827.62010742,E,3,12,,,M*00");
  ASSERT_TRUE(d.ok()) << d.reason;
  const auto& g = std::get<Ggk>(d.message);
  EXPECT_EQ(g.quality, 3);
  EXPECT_EQ(trimble_quality_name(3), "RTK fix");
  EXPECT_FALSE(g.dop.has_value());
  EXPECT_FALSE(g.height_ellipsoid_m.has_value());
  EXPECT_EQ(trimble_quality_name(200), "unknown");
}

TEST(NmeaTrimble, HeightWithoutPrefixIsAnError) {
  const Decoded d = decode("$PTNL,GGK,102939.00,051910,5000.97323841,N,00827.62010742,E,5,09,1.9,150.790,M*00");
  EXPECT_EQ(d.status, DecodeStatus::BadField);
  EXPECT_EQ(d.field, 11);
}

TEST(NmeaDecode, EmptyFieldsAreAbsentNotZero) {
  // Septentrio PolarRx2 from gpsd's polarx2.log: no altitude, no geoid separation, no DGPS.
  const Decoded d = decode("$GPGGA,112257.00,3844.24011,N,00908.43828,W,1,03,10.5,,,,,,*72");
  ASSERT_TRUE(d.ok());
  const auto& g = std::get<Gga>(d.message);
  EXPECT_TRUE(g.fix_valid());
  EXPECT_NEAR(*g.lat_deg, 38.0 + 44.24011 / 60.0, 1e-12);
  EXPECT_NEAR(*g.lon_deg, -(9.0 + 8.43828 / 60.0), 1e-12);
  EXPECT_EQ(g.quality, 1);
  EXPECT_EQ(g.satellites, 3);
  EXPECT_DOUBLE_EQ(*g.hdop, 10.5);
  EXPECT_FALSE(g.alt_msl_m.has_value());
  EXPECT_FALSE(g.geoid_sep_m.has_value());
  EXPECT_FALSE(g.dgps_age_s.has_value());
  EXPECT_FALSE(g.dgps_station.has_value());

  const Decoded e = decode("$GPGGA,,,,,,0,,,,,,,,*66");
  ASSERT_TRUE(e.ok());
  const auto& n = std::get<Gga>(e.message);
  EXPECT_FALSE(n.time.has_value());
  EXPECT_FALSE(n.lat_deg.has_value());
  EXPECT_FALSE(n.fix_valid());
}

TEST(NmeaDecode, TalkerAgnostic) {
  const std::string body = "GGA,132820.60,4134.49821229,N,09345.03351845,W,4,09,1.0,278.020,M,-31.442,M,7.6,0133";
  for (const char* talker : {"GP", "GN", "GL", "GA", "GB", "BD", "GQ"}) {
    const std::string line = std::string("$") + talker + body + "*00";
    const Decoded d = decode(line);
    ASSERT_TRUE(d.ok()) << talker;
    EXPECT_EQ(d.talker, talker);
    EXPECT_EQ(d.type, "GGA");
    const auto& g = std::get<Gga>(d.message);
    EXPECT_EQ(g.quality, 4);
    EXPECT_DOUBLE_EQ(*g.alt_msl_m, 278.020);
    EXPECT_DOUBLE_EQ(*g.geoid_sep_m, -31.442);
    EXPECT_DOUBLE_EQ(*g.dgps_age_s, 7.6);
    EXPECT_EQ(g.dgps_station, 133);
    EXPECT_EQ(g.time, tod(13, 28, 20'600'000'000));
  }
}

TEST(NmeaDecode, RmcFieldsAndValidity) {
  const Decoded d = decode("$GPRMC,112257.00,A,3844.24011,N,00908.43828,W,0.1,339.1,220312,5.6,W,A*26");
  ASSERT_TRUE(d.ok()) << d.reason;
  const auto& r = std::get<Rmc>(d.message);
  EXPECT_TRUE(r.fix_valid());
  EXPECT_EQ(r.date, (Date{2012, 3, 22}));
  EXPECT_DOUBLE_EQ(*r.speed_kn, 0.1);
  EXPECT_DOUBLE_EQ(*r.course_true_deg, 339.1);
  EXPECT_DOUBLE_EQ(*r.magvar_deg, -5.6);  // west negative
  EXPECT_EQ(r.mode, 'A');
  const Decoded v = decode("$GNRMC,003956.00,V,,,,,,,120419,,,N,V*00");
  ASSERT_TRUE(v.ok()) << v.reason;
  EXPECT_FALSE(std::get<Rmc>(v.message).fix_valid());
  EXPECT_EQ(std::get<Rmc>(v.message).nav_status, 'V');
}

TEST(NmeaDecode, ZdaGstGns) {
  const Decoded z = decode("$GPZDA,213121.000,07,04,2016,-05,30*52");
  ASSERT_TRUE(z.ok()) << z.reason;
  const auto& zd = std::get<Zda>(z.message);
  EXPECT_EQ(zd.date, (Date{2016, 4, 7}));
  EXPECT_EQ(zd.time, tod(21, 31, 21'000'000'000));
  EXPECT_EQ(zd.zone_hours, -5);
  EXPECT_EQ(zd.zone_minutes, 30);

  const Decoded g = decode("$GNGST,003956.00,235111,,,,2.3,3.5,4.0*46");
  ASSERT_TRUE(g.ok());
  const auto& gs = std::get<Gst>(g.message);
  EXPECT_DOUBLE_EQ(*gs.rms_m, 235111.0);
  EXPECT_FALSE(gs.sigma_major_m || gs.sigma_minor_m || gs.orient_deg);
  EXPECT_DOUBLE_EQ(*gs.sigma_lat_m, 2.3);
  EXPECT_DOUBLE_EQ(*gs.sigma_lon_m, 3.5);
  EXPECT_DOUBLE_EQ(*gs.sigma_alt_m, 4.0);

  const Decoded n = decode("$GNGNS,112257.00,3844.24011,N,00908.43828,W,RNN,13,0.9,412.5,48.1,2.0,0021,S*57");
  ASSERT_TRUE(n.ok()) << n.reason;
  const auto& gn = std::get<Gns>(n.message);
  EXPECT_EQ(gn.mode_text(), "RNN");
  EXPECT_TRUE(gn.fix_valid());
  EXPECT_EQ(gn.satellites, 13);
  EXPECT_DOUBLE_EQ(*gn.alt_msl_m, 412.5);
  EXPECT_DOUBLE_EQ(*gn.geoid_sep_m, 48.1);
  EXPECT_EQ(gn.dgps_station, 21);
  EXPECT_EQ(gn.nav_status, 'S');
  const Decoded nn = decode("$GPGNS,112257.00,3844.24011,N,00908.43828,W,NN,03,10.5,,,,*57");
  ASSERT_TRUE(nn.ok());
  EXPECT_FALSE(std::get<Gns>(nn.message).fix_valid());
}

TEST(NmeaDecode, FractionalSecondsKeepNanosecondResolution) {
  const Decoded d = decode("$PTNL,EVT,221212.000008,1,5026,1893,1,17*4F");
  ASSERT_TRUE(d.ok());
  const Decoded g = decode("$GPGGA,235960.123456789,4134.5,N,09345.0,W,1,09,1.0,1.0,M,,,,*00");
  ASSERT_TRUE(g.ok()) << g.reason;  // 23:59:60 is a leap second, valid
  EXPECT_EQ(std::get<Gga>(g.message).time, tod(23, 59, 60'123'456'789));
}

TEST(NmeaDecode, MalformedFieldsAreErrorsWithTheFieldIndex) {
  struct Case {
    const char* s;
    int field;
  } cases[] = {
      {"$GPGGA,13x820.60,4134.4982,N,09345.0335,W,2,09,1.0,278.0,M,-31.4,M,,*00", 1},
      {"$GPGGA,246000.00,4134.4982,N,09345.0335,W,2,09,1.0,278.0,M,-31.4,M,,*00", 1},
      {"$GPGGA,132820.60,4160.4982,N,09345.0335,W,2,09,1.0,278.0,M,-31.4,M,,*00", 2},  // 60 minutes
      {"$GPGGA,132820.60,4134.4982,X,09345.0335,W,2,09,1.0,278.0,M,-31.4,M,,*00", 3},
      {"$GPGGA,132820.60,4134.4982,,09345.0335,W,2,09,1.0,278.0,M,-31.4,M,,*00", 3},
      {"$GPGGA,132820.60,4134.4982,N,19345.0335,W,2,09,1.0,278.0,M,-31.4,M,,*00", 4},  // 193 deg
      {"$GPGGA,132820.60,4134.4982,N,09345.0335,W,Q,09,1.0,278.0,M,-31.4,M,,*00", 6},
      {"$GPGGA,132820.60,4134.4982,N,09345.0335,W,2,09,1.0,27e8,M,-31.4,M,,*00", 9},
      {"$GPGGA,132820.60,4134.4982,N,09345.0335,W,2,09,1.0,nan,M,-31.4,M,,*00", 9},
      {"$GPGGA,132820.60,4134.4982,N,09345.0335,W,2,09,1.0,278.0,F,-31.4,M,,*00", 10},
      {"$GPRMC,112257.00,A,3844.24011,N,00908.43828,W,0.1,339.1,221312,5.6,E,A*00", 9},
      {"$GPRMC,112257.00,X,3844.24011,N,00908.43828,W,0.1,339.1,220312,5.6,E,A*00", 2},
      {"$GPZDA,112257.00,32,03,2012,,*00", 2},
      {"$GNGNS,112257.00,3844.24011,N,00908.43828,W,AX,03,10.5,,,,*00", 6},
      {"$PTNL,PJK,202831.50,131112,+805083.350,N,+388997.346,E,10,09,1.5,GHT+25.478,M*00", 3},
  };
  for (const auto& c : cases) {
    const Decoded d = decode(c.s);
    EXPECT_EQ(d.status, DecodeStatus::BadField) << c.s;
    EXPECT_EQ(d.field, c.field) << c.s << ": " << d.reason;
    EXPECT_STRNE(d.reason, "") << c.s;
    EXPECT_FALSE(d.supported()) << c.s;  // nothing half-decoded leaks out
  }
}

TEST(NmeaDecode, BadAddresses) {
  for (const char* s : {"", "GPGGA,1", "$", "$gpgga,1*00", "$GPGGAX,1*00", "$P,1*00", "$G", "$GP-GA,1"}) {
    const Decoded d = decode(s);
    EXPECT_EQ(d.status, DecodeStatus::BadAddress) << s;
  }
  const Decoded vtg = decode("$GPVTG,,T,,M,0.048,N,0.089,K,D*2B");
  EXPECT_TRUE(vtg.ok());
  EXPECT_FALSE(vtg.supported());
  EXPECT_EQ(vtg.type, "VTG");
}

TEST(NmeaDecode, MessageTimeAndDate) {
  const Decoded r = decode("$GPRMC,112257.00,A,3844.24011,N,00908.43828,W,0.1,339.1,220312,5.6,E,A*26");
  EXPECT_EQ(message_time(r.message), tod(11, 22, 57'000'000'000));
  EXPECT_EQ(message_date(r.message), (Date{2012, 3, 22}));
  const Decoded g = decode("$GPGST,112257.00,0.387,317.719,3.872,1.791,317.563,10.659,180.746*61");
  EXPECT_TRUE(message_time(g.message).has_value());
  EXPECT_FALSE(message_date(g.message).has_value());
  EXPECT_FALSE(message_time(Message{}).has_value());
}
