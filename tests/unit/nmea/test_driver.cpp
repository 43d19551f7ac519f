// NmeaDriver through a scripted fake ByteStream (deterministic reads, stamps, disconnects) and
// through a real pty pair with the IO helper's SerialPort; EpochAssembler on gpsd samples.
// Expected GPS times were computed outside this code: calendar.timegm(UTC) - 315964800 + (GPS-UTC
// from the IERS table: 15 s in 2010-2012H1, 17 s 2015H2-2016, 18 s since 2017).
#include <gtest/gtest.h>

#include <cmath>
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fcntl.h>
#include <mutex>
#include <sstream>
#include <stdlib.h>
#include <thread>
#include <unistd.h>

#include "drivers/io/serial.hpp"
#include "drivers/nmea/epoch.hpp"
#include "drivers/nmea/nmea_driver.hpp"
#include "tests/unit/nmea/fake_stream.hpp"
#include "tests/unit/nmea/nmea_test_util.hpp"

using namespace trolley;
using namespace trolley::nmea;
using trolley::nmea::test::FakeStream;
using trolley::nmea::test::Rec;
using trolley::nmea::test::RecordingSink;
using trolley::nmea::test::read_file;

namespace {

constexpr int64_t kS = 1000000000;

NmeaDriverConfig test_config() {
  NmeaDriverConfig c;
  c.char_time = Duration::from_ns(86806);  // 10 bits at 115 200 Bd
  c.read_timeout = Duration::from_ms(5);
  c.backoff.initial = Duration::from_ms(1);
  c.backoff.max = Duration::from_ms(4);
  c.gps_source = 3;
  c.reference = GpsTime::from_ns(1268573318 * kS);  // 2020-03-18: keeps 2010..2030 data unmoved
  return c;
}

void run_until_drained(NmeaDriver& d, FakeStream& s) {
  std::jthread t([&](std::stop_token st) { d.run(st); });
  s.wait_done();
  t.request_stop();
}

std::string sentences_of(const std::string& log_path) {
  std::istringstream in(read_file(log_path));
  std::string line, out;
  while (std::getline(in, line))
    if (!line.empty() && line[0] == '$') out += line + (line.back() == '\r' ? "\n" : "\r\n");
  return out;
}

template <class T>
T decode_as(const Rec& r) {
  T v;
  EXPECT_TRUE(T::decode(r.payload, v));
  return v;
}

const std::string kGga = "$GPGGA,132820.60,4134.49821229,N,09345.03351845,W,2,09,1.0,278.020,M,-31.442,M,7.6,0133*7E\r\n";
const std::string kRmc = "$GPRMC,132820.60,A,4134.49821229,N,09345.03351845,W,3.252,92.308,180320,11.5985,E,D*1A\r\n";

}  // namespace

TEST(NmeaEpoch, GpsdFuzzyCasesGiveOneFixPerEpochAtTheRightGpsTime) {
  EpochAssembler a({7, GpsTime::from_ns(1268573318 * kS)});
  std::istringstream in(sentences_of("tests/data/external/gpsd/nmea-fuzzy-cases.log"));
  std::string line;
  std::vector<log::GpsFix> fixes;
  int time_messages = 0;
  while (std::getline(in, line)) {
    const Decoded d = decode(line);
    ASSERT_TRUE(d.ok());
    if (auto tm = a.time_message(d.message)) {
      ++time_messages;
      EXPECT_EQ(tm->gps_source, 7);
      if (line.find("132820.60") != std::string::npos) {
        EXPECT_EQ(tm->reported.ns(), 1268573318 * kS + 600000000) << line;
      }
    }
    if (a.add(d.message, HostTime::from_ns(0))) fixes.push_back(a.fix());
  }
  if (a.flush()) fixes.push_back(a.fix());
  EXPECT_EQ(time_messages, 28);  // every GGA and RMC of the file has a valid fix
  ASSERT_EQ(fixes.size(), 14u);  // 14 GGA+RMC epochs
  EXPECT_EQ(fixes[0].epoch.ns(), 1268573318 * kS + 600000000);
  EXPECT_NEAR(fixes[0].lat_deg, 41 + 34.49821229 / 60, 1e-12);
  EXPECT_NEAR(fixes[0].lon_deg, -(93 + 45.03351845 / 60), 1e-12);
  EXPECT_DOUBLE_EQ(fixes[0].alt_msl_m, 278.020);
  EXPECT_DOUBLE_EQ(fixes[0].geoid_sep_m, -31.442);
  EXPECT_DOUBLE_EQ(fixes[0].hdop, 1.0);
  EXPECT_EQ(fixes[0].quality, 2);
  EXPECT_EQ(fixes[0].satellites, 9);
  EXPECT_TRUE(std::isnan(fixes[0].sigma_lat_m));  // no GST in this file: absent, not zero
  EXPECT_TRUE(std::isnan(fixes[0].grid_north_m));
  EXPECT_EQ(fixes[13].quality, 4);  // RTK fixed at the end
  // 2020-03-18 13:39:00.90 UTC
  EXPECT_EQ(fixes[13].epoch.ns(), (1268573318 + (13 * 3600 + 39 * 60) - (13 * 3600 + 28 * 60 + 20)) * kS + 900000000);
}

TEST(NmeaEpoch, GstSigmasJoinTheirEpochAndGgaOnlyEpochsTakeTheLastDate) {
  // iSync (u-blox): RMC, GGA, GST, ZDA per second, 2016-02-03 (GPS-UTC 17 s).
  EpochAssembler a({0, GpsTime::from_ns(1138540536 * kS)});
  std::istringstream in(sentences_of("tests/data/external/gpsd/isync.log"));
  std::string line;
  std::vector<log::GpsFix> fixes;
  while (std::getline(in, line)) {
    Framer f;
    bool ok = false;
    for (char c : line + "\n") ok |= f.push(c) && f.frame().status == FrameStatus::Ok;
    if (!ok) continue;
    const Decoded d = decode(line);
    if (d.ok() && a.add(d.message, HostTime::from_ns(0))) fixes.push_back(a.fix());
  }
  if (a.flush()) fixes.push_back(a.fix());
  ASSERT_GE(fixes.size(), 10u);
  EXPECT_EQ(fixes[0].epoch.ns(), 1138540536 * kS);  // 2016-02-03 13:15:19 UTC
  EXPECT_DOUBLE_EQ(fixes[0].sigma_lat_m, 0.70);     // $GPGST,131519.00,11,,,,0.70,0.49,1.1
  EXPECT_DOUBLE_EQ(fixes[0].sigma_lon_m, 0.49);
  EXPECT_DOUBLE_EQ(fixes[0].sigma_alt_m, 1.1);
  EXPECT_DOUBLE_EQ(fixes[0].alt_msl_m, 218.1);
  EXPECT_EQ(fixes[1].epoch.ns(), (1138540536 + 1) * kS);
}

TEST(NmeaEpoch, TrimblePjkAndGgkDatesAreMonthDayYear) {
  EpochAssembler a({0, GpsTime::from_ns(1010348926 * kS)});
  const Decoded pjk = decode("$PTNL,PJK,202831.50,011112,+805083.350,N,+388997.346,E,10,09,1.5,GHT+25.478,M*77");
  const auto tm = a.time_message(pjk.message);
  ASSERT_TRUE(tm.has_value());
  EXPECT_EQ(tm->kind, log::TimeMessageKind::Pjk);
  EXPECT_EQ(tm->reported.ns(), 1010348926 * kS + 500000000);  // 2012-01-11 20:28:31.5 UTC
  EXPECT_FALSE(a.add(pjk.message, HostTime::from_ns(5)));
  ASSERT_TRUE(a.flush());
  EXPECT_DOUBLE_EQ(a.fix().grid_north_m, 805083.350);
  EXPECT_DOUBLE_EQ(a.fix().grid_east_m, 388997.346);
  EXPECT_EQ(a.fix().quality, 5);  // Trimble 10 (OmniSTAR HP/XP) -> float class
  EXPECT_EQ(a.fix_host_time().ns(), 5);

  EpochAssembler b({0, GpsTime::from_ns(958300194 * kS)});
  const Decoded ggk = decode("$PTNL,GGK,102939.00,051910,5000.97323841,N,00827.62010742,E,5,09,1.9,EHT150.790,M*73");
  const auto tg = b.time_message(ggk.message);
  ASSERT_TRUE(tg.has_value());
  EXPECT_EQ(tg->reported.ns(), 958300194 * kS);  // 2010-05-19 10:29:39 UTC
}

TEST(NmeaEpoch, NoFixNoTimeMessageAndNoFixRecord) {
  EpochAssembler a({0, GpsTime::from_ns(1268573318 * kS)});
  const Decoded v = decode("$GPRMC,132820.60,V,,,,,,,180320,,,N*00");
  ASSERT_TRUE(v.ok());
  EXPECT_FALSE(a.time_message(v.message).has_value());
  const Decoded g = decode("$GPGGA,132820.60,,,,,0,00,,,,,,,*00");
  ASSERT_TRUE(g.ok());
  EXPECT_FALSE(a.time_message(g.message).has_value());
  a.add(v.message, HostTime{});
  a.add(g.message, HostTime{});
  EXPECT_FALSE(a.flush());
}

TEST(NmeaDriverFake, RawBytesAreLoggedExactlyWithTheReadStamps) {
  const std::string data = sentences_of("tests/data/external/gpsd/nmea-rtk.log");
  std::deque<FakeStream::Step> script;
  std::string sent;
  int64_t t = 1000 * kS;
  for (size_t pos = 0, k = 0; pos < data.size(); ++k) {
    const size_t n = std::min<size_t>(1 + (k * 37) % 300, data.size() - pos);
    script.push_back({FakeStream::Step::Data, data.substr(pos, n), HostTime::from_ns(t)});
    sent += data.substr(pos, n);
    pos += n;
    t += 50000000;
  }
  FakeStream s(script);
  RecordingSink sink;
  NmeaDriver d(s, sink, test_config());
  run_until_drained(d, s);
  std::string logged;
  const auto raws = sink.of(log::RecordType::RawBytes);
  ASSERT_EQ(raws.size(), script.size());
  for (size_t i = 0; i < raws.size(); ++i) {
    logged.append(reinterpret_cast<const char*>(raws[i].payload.data()), raws[i].payload.size());
    EXPECT_EQ(raws[i].host.ns(), script[i].first_byte_time.ns());
  }
  EXPECT_EQ(logged, sent);
  const auto st = d.status();
  EXPECT_EQ(st.bytes, sent.size());
  EXPECT_EQ(st.decode_errors, 0u);
  EXPECT_EQ(sink.of(log::RecordType::TimeMessage).size(), 244u);  // every GGA and RMC: valid fixes
  EXPECT_EQ(sink.of(log::RecordType::GpsFix).size(), 122u);       // 122 epochs of GGA + RMC
  EXPECT_EQ(d.framer_counters().ok, 244u);
}

TEST(NmeaDriverFake, SentenceArrivalIsBackDatedByItsOffsetInTheRead) {
  // Read 1: GGA + first 10 bytes of RMC. Read 2: rest of RMC. Arrival of the RMC = read 1's first
  // byte time + offset of its '$' in read 1 × char time.
  const HostTime t1 = HostTime::from_ns(50 * kS), t2 = HostTime::from_ns(51 * kS);
  FakeStream s({{FakeStream::Step::Data, kGga + kRmc.substr(0, 10), t1},
                {FakeStream::Step::Data, kRmc.substr(10), t2}});
  RecordingSink sink;
  NmeaDriver d(s, sink, test_config());
  run_until_drained(d, s);
  const auto tms = sink.of(log::RecordType::TimeMessage);
  ASSERT_EQ(tms.size(), 2u);
  EXPECT_EQ(tms[0].host.ns(), t1.ns());
  EXPECT_EQ(tms[1].host.ns(), t1.ns() + 86806 * static_cast<int64_t>(kGga.size()));
  const auto tm0 = decode_as<log::TimeMessage>(tms[0]);
  EXPECT_EQ(tm0.kind, log::TimeMessageKind::Gga);
  EXPECT_EQ(tm0.gps_source, 3);
  EXPECT_EQ(tm0.reported.ns(), 1268573318 * kS + 600000000);
  EXPECT_EQ(decode_as<log::TimeMessage>(tms[1]).kind, log::TimeMessageKind::Rmc);
  const auto fixes = sink.of(log::RecordType::GpsFix);
  ASSERT_EQ(fixes.size(), 1u);  // emitted after the quiet read (timeout) that follows
  EXPECT_EQ(fixes[0].host.ns(), t1.ns());
  const auto fix = decode_as<log::GpsFix>(fixes[0]);
  EXPECT_EQ(fix.epoch.ns(), 1268573318 * kS + 600000000);
  ASSERT_TRUE(d.latest_fix().has_value());
  EXPECT_EQ(d.latest_fix()->first.epoch.ns(), fix.epoch.ns());
}

TEST(NmeaDriverFake, DecodeErrorsAreCountedAndRecorded) {
  std::string bad = kGga;
  bad[20] = '9';  // checksum no longer matches
  const std::string nocs = "$GPZDA,132820.60,18,03,2020,00,00\r\n";
  const std::string badfield = "$GPGGA,13x820.60,4134.4982,N,09345.0335,W,2,09,1.0,278.0,M,-31.4,M,,*";
  unsigned x = 0;
  for (char c : badfield.substr(1, badfield.size() - 2)) x ^= static_cast<unsigned char>(c);
  char cs[8];
  std::snprintf(cs, sizeof cs, "%02X\r\n", x);
  FakeStream s({{FakeStream::Step::Data, bad + nocs + badfield + cs + kGga, HostTime::from_ns(kS)}});
  RecordingSink sink;
  NmeaDriver d(s, sink, test_config());
  run_until_drained(d, s);
  const auto st = d.status();
  EXPECT_EQ(st.decode_errors, 3u);
  EXPECT_EQ(st.errors, 3u);
  EXPECT_NE(st.last_error.find("field 1"), std::string::npos) << st.last_error;
  int errors = 0, recovered = 0;
  for (const auto& r : sink.of(log::RecordType::DeviceStatus)) {
    const auto ds = decode_as<log::DeviceStatus>(r);
    if (ds.state == log::DeviceState::Error) ++errors;
    if (ds.text.find("recovered") != std::string::npos) ++recovered;
  }
  EXPECT_GE(errors, 1);  // rate-limited: consecutive errors share a record
  EXPECT_EQ(recovered, 1);
  EXPECT_EQ(sink.of(log::RecordType::TimeMessage).size(), 1u);  // only the good GGA
}

TEST(NmeaDriverFake, DisconnectIsReportedAndTheStreamReopenedWithBackoff) {
  FakeStream s({{FakeStream::Step::Data, kGga.substr(0, 40), HostTime::from_ns(kS)},
                {FakeStream::Step::Closed, "", {}},
                {FakeStream::Step::OpenFail, "", {}},
                {FakeStream::Step::OpenFail, "", {}},
                {FakeStream::Step::Data, kGga.substr(40) + kRmc, HostTime::from_ns(3 * kS)},
                {FakeStream::Step::Data, kGga, HostTime::from_ns(4 * kS)}});
  RecordingSink sink;
  NmeaDriver d(s, sink, test_config());
  run_until_drained(d, s);
  std::vector<log::DeviceState> states;
  for (const auto& r : sink.of(log::RecordType::DeviceStatus)) states.push_back(decode_as<log::DeviceStatus>(r).state);
  ASSERT_GE(states.size(), 3u);
  EXPECT_EQ(states.front(), log::DeviceState::Connected);
  EXPECT_EQ(states[1], log::DeviceState::Disconnected);
  EXPECT_EQ(states.back(), log::DeviceState::Connected);
  EXPECT_EQ(s.opens, 2);
  const auto st = d.status();
  EXPECT_EQ(st.reconnects, 1u);
  EXPECT_EQ(st.state, "stopped");
  // The half GGA before the unplug is dropped silently with the reset (it never completes); the
  // tail after the reconnect is garbage; the RMC and the full GGA decode.
  EXPECT_EQ(sink.of(log::RecordType::TimeMessage).size(), 2u);
  EXPECT_EQ(st.decode_errors, 0u);
}

TEST(NmeaDriverPty, DecodesSentencesWrittenToAPseudoTerminal) {
  // A pty pair opened here: the master plays the receiver, the driver reads the slave through
  // io::SerialPort at 115 200 Bd. Waits are generous (10 s / 20 s) for a loaded 2-core machine.
  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(grantpt(master), 0);
  ASSERT_EQ(unlockpt(master), 0);
  io::SerialConfig sc;
  sc.path = ptsname(master);
  sc.baud = 115200;
  io::SerialPort port(sc);
  RecordingSink sink;
  NmeaDriverConfig cfg = test_config();
  cfg.char_time = io::char_time(sc);
  std::atomic<int> fixes{0};
  cfg.on_fix = [&](const log::GpsFix&, HostTime) { ++fixes; };
  NmeaDriver d(port, sink, cfg);
  std::jthread t([&](std::stop_token st) { d.run(st); });
  const std::string data = sentences_of("tests/data/external/gpsd/nmea-fuzzy-cases.log");
  for (int i = 0; i < 2000 && d.status().state != "connected"; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(d.status().state, "connected");
  ASSERT_EQ(write(master, data.data(), data.size()), static_cast<ssize_t>(data.size()));
  for (int i = 0; i < 4000 && fixes < 14; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  t.request_stop();
  t.join();
  close(master);
  EXPECT_EQ(fixes.load(), 14);
  EXPECT_EQ(sink.of(log::RecordType::TimeMessage).size(), 28u);
  HostTime last;
  std::string logged;
  for (const auto& r : sink.of(log::RecordType::RawBytes)) {
    EXPECT_GE(r.host, last);  // arrival stamps are monotonic
    last = r.host;
    logged.append(reinterpret_cast<const char*>(r.payload.data()), r.payload.size());
  }
  EXPECT_EQ(logged, data);
}

TEST(NmeaEpoch, TimeOfDayOnlySentencesCrossMidnightAfterTheLastDate) {
  // RMC dated 2020-03-18 23:59:59, then GGAs only: 00:00:00 belongs to 2020-03-19, and a day
  // later (simulated by a chain of GGAs every 6 h) the date keeps advancing.
  EpochAssembler a({0, GpsTime::from_ns(1268573318 * kS)});
  const Decoded rmc = decode("$GPRMC,235959.00,A,4134.5,N,09345.0,W,0.1,1.0,180320,,,A*00");
  ASSERT_TRUE(rmc.ok());
  const auto t0 = a.gps_time(rmc.message);
  ASSERT_TRUE(t0.has_value());
  // 2020-03-18 23:59:59 UTC = timegm 1584575999 -> GPS 1584575999 - 315964800 + 18
  EXPECT_EQ(t0->ns(), int64_t{1268611217} * kS);
  int64_t expect = 1268611217 + 1;
  for (const char* hhmmss : {"000000.00", "060000.00", "120000.00", "180000.00", "000000.00"}) {
    const std::string line = std::string("$GPGGA,") + hhmmss + ",4134.5,N,09345.0,W,1,08,1.0,1.0,M,,,,*00";
    const Decoded g = decode(line);
    ASSERT_TRUE(g.ok());
    const auto t = a.gps_time(g.message);
    ASSERT_TRUE(t.has_value()) << hhmmss;
    EXPECT_EQ(t->ns(), expect * kS) << hhmmss;
    expect += 6 * 3600;
  }
}
