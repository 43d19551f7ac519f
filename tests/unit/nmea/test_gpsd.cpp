// The NMEA codec against gpsd's regression suite (tests/data/external/gpsd/, see its
// PROVENANCE.md): real receiver byte streams (*.log) and, in *.log.chk, each sentence gpsd
// accepted echoed, followed by the JSON reports gpsd produced after it.
//
// What is compared, and why it is matched the way it is:
//  - Framing: the sentences this framer trusts, in order, are exactly the sentences gpsd echoed.
//    Everything else in the .log (comments, the collided fragments in isync.log) must not frame
//    as a trusted sentence.
//  - gpsd reports at the end of its cycle and MERGES several sentences of one epoch into one TPV
//    (time from RMC/ZDA, altitude from GGA, ...), and repeats TPVs after GSA/GBS/PSTI sentences.
//    So a TPV/GST report with a "time" is matched to the epoch group: all sentences decoded so
//    far whose UTC time of day equals the report's (to gpsd's printed 1 ms). Every GGA, GNS, RMC
//    in that group must agree with the report's lat/lon (printed with 9 decimals: 1e-9 deg,
//    half a unit of the last printed digit plus margin for the different degree/minute
//    arithmetic), altMSL/altHAE (printed with 4 decimals: 1e-4 m), every RMC/ZDA date with the
//    report's date, and the fix mode derived here (see derived_mode) with gpsd's "mode".
//    GGA quality codes 1, 2, 4, 5 must give gpsd's "status" (1 = plain fix, not printed; 2 DGPS;
//    3 RTK fixed; 4 RTK float).
//    A report without "time" (before gpsd knew the date) is matched to the sentence it follows.
//  - GST reports are compared field by field (printed with 3 decimals: 1e-3 m / deg); an empty
//    field in the sentence must be absent in the report and vice versa.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "drivers/nmea/sentences.hpp"
#include "tests/unit/nmea/nmea_test_util.hpp"

namespace fs = std::filesystem;
using namespace trolley::nmea;
using trolley::nmea::test::frame_all;
using trolley::nmea::test::read_file;

namespace {

const char* kGpsdDir = "tests/data/external/gpsd";

struct ChkEntry {
  std::string sentence;
  std::vector<nlohmann::json> reports;
};

std::vector<ChkEntry> read_chk(const std::string& path) {
  std::vector<ChkEntry> out;
  std::istringstream in(read_file(path));
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.pop_back();
    if (line.empty()) continue;
    if (line[0] == '{') {
      if (out.empty()) ADD_FAILURE() << path << ": report before any sentence";
      else out.back().reports.push_back(nlohmann::json::parse(line));
    } else {
      out.push_back({line, {}});
    }
  }
  return out;
}

std::vector<std::string> gpsd_logs() {
  std::vector<std::string> logs;
  for (const auto& e : fs::directory_iterator(kGpsdDir))
    if (e.path().extension() == ".log") logs.push_back(e.path().string());
  std::sort(logs.begin(), logs.end());
  return logs;
}

/// gpsd's ISO time "2020-03-18T13:28:20.600Z" -> date + ms of day.
bool parse_iso(const std::string& s, Date& d, int64_t& ms_of_day) {
  int y, mo, da, h, mi;
  double sec;
  if (std::sscanf(s.c_str(), "%d-%d-%dT%d:%d:%lfZ", &y, &mo, &da, &h, &mi, &sec) != 6) return false;
  d = Date{static_cast<int16_t>(y), static_cast<uint8_t>(mo), static_cast<uint8_t>(da)};
  ms_of_day = (int64_t{h} * 3600 + mi * 60) * 1000 + std::llround(sec * 1000.0);
  return true;
}

int64_t ms_of_day(const TimeOfDay& t) { return (t.ns_of_day() + 500000) / 1000000; }

/// gpsd's fix mode as this decoder sees a sentence: 1 = no fix, 2 = 2D, 3 = 3D (GGA/GNS with an
/// altitude); RMC alone gives at most 2D. 0 = the sentence says nothing about the mode.
int derived_mode(const Message& m) {
  if (auto* g = std::get_if<Gga>(&m)) return !g->fix_valid() ? 1 : g->alt_msl_m ? 3 : 2;
  if (auto* g = std::get_if<Gns>(&m)) return !g->fix_valid() ? 1 : g->alt_msl_m ? 3 : 2;
  if (auto* r = std::get_if<Rmc>(&m)) return r->fix_valid() ? 2 : 1;
  return 0;
}

struct Position {
  std::optional<double> lat, lon, alt_msl, sep;
};
std::optional<Position> position_of(const Message& m) {
  if (auto* g = std::get_if<Gga>(&m)) return Position{g->lat_deg, g->lon_deg, g->alt_msl_m, g->geoid_sep_m};
  if (auto* g = std::get_if<Gns>(&m)) return Position{g->lat_deg, g->lon_deg, g->alt_msl_m, g->geoid_sep_m};
  if (auto* r = std::get_if<Rmc>(&m)) return Position{r->lat_deg, r->lon_deg, std::nullopt, std::nullopt};
  return std::nullopt;
}

constexpr double kDegTol = 1e-9;   // 9 printed decimals
constexpr double kAltTol = 1e-4;   // 4 printed decimals
constexpr double kGstTol = 1e-3;   // 3 printed decimals

struct Counts {
  int tpv_time = 0, tpv_status = 0, tpv_latlon = 0, tpv_alt = 0, tpv_hae = 0, tpv_mode = 0, dates = 0, gst = 0;
};

/// Compares one position sentence with a TPV report.
void check_position(const std::string& where, const Message& m, const nlohmann::json& tpv, Counts& c) {
  const auto p = position_of(m);
  if (!p) return;
  if (tpv.contains("lat") && p->lat) {
    EXPECT_NEAR(*p->lat, tpv["lat"].get<double>(), kDegTol) << where;
    EXPECT_NEAR(*p->lon, tpv["lon"].get<double>(), kDegTol) << where;
    ++c.tpv_latlon;
  }
  if (p->alt_msl) {
    ASSERT_TRUE(tpv.contains("altMSL")) << where << ": altitude decoded but gpsd reports none";
    EXPECT_NEAR(*p->alt_msl, tpv["altMSL"].get<double>(), kAltTol) << where;
    ++c.tpv_alt;
    if (p->sep) {
      ASSERT_TRUE(tpv.contains("altHAE")) << where;
      EXPECT_NEAR(*p->alt_msl + *p->sep, tpv["altHAE"].get<double>(), kAltTol) << where;
      EXPECT_NEAR(*p->sep, tpv["geoidSep"].get<double>(), 1e-3) << where;
      ++c.tpv_hae;
    }
  }
}

void check_gst(const std::string& where, const Gst& g, const nlohmann::json& r, Counts& c) {
  const std::pair<const char*, std::optional<double>> fields[] = {
      {"rms", g.rms_m},           {"major", g.sigma_major_m}, {"minor", g.sigma_minor_m},
      {"orient", g.orient_deg},   {"lat", g.sigma_lat_m},     {"lon", g.sigma_lon_m},
      {"alt", g.sigma_alt_m}};
  for (const auto& [key, value] : fields) {
    ASSERT_EQ(value.has_value(), r.contains(key)) << where << ": GST field " << key;
    if (value) {
      EXPECT_NEAR(*value, r[key].get<double>(), kGstTol) << where << ": GST " << key;
    }
  }
  ++c.gst;
}

struct Decodedcopy {
  std::string text;
  Message message;
};

}  // namespace

TEST(NmeaGpsd, TrustedFramesAreExactlyTheSentencesGpsdAccepted) {
  const auto logs = gpsd_logs();
  ASSERT_GE(logs.size(), 6u) << "gpsd sample logs missing in " << kGpsdDir;
  int reassembled_by_gpsd = 0;
  for (const auto& log : logs) {
    const auto chk = read_chk(log + ".chk");
    const std::string bytes = read_file(log);
    std::vector<std::string> trusted;
    for (const auto& f : frame_all(bytes))
      if (f.status == FrameStatus::Ok) trusted.push_back(f.text);
    // Walk gpsd's accepted sentences in order; each must be the next trusted frame here.
    // Exclusion: gpsd glues a sentence interrupted by an injected packet back together when the
    // pieces checksum (isync.log: "$GPGSV,...,36,0" + "$PTNTA...*18" + "5,34,...*71"). This
    // framer rejects the pieces instead (the safe direction: nothing is trusted that did not
    // arrive contiguously). Such sentences are skipped and counted; no other skip is allowed.
    size_t j = 0;
    for (const auto& e : chk) {
      if (j < trusted.size() && trusted[j] == e.sentence) {
        ++j;
      } else {
        ++reassembled_by_gpsd;
        EXPECT_NE(log.find("isync"), std::string::npos) << log << ": gpsd accepted, not trusted here: " << e.sentence;
      }
    }
    EXPECT_EQ(j, trusted.size()) << log << ": trusted here but not accepted by gpsd: "
                                 << (j < trusted.size() ? trusted[j] : "");
  }
  EXPECT_EQ(reassembled_by_gpsd, 1);  // the one collision in isync.log
}

TEST(NmeaGpsd, CollidedSentencesInIsyncAreNotTrusted) {
  // isync.log holds a u-blox GSV interrupted by an injected $PTNTA packet; gpsd kept only the
  // $PTNTA. Here both fragments of the GSV must be rejected (Truncated / garbage).
  const auto frames = frame_all(read_file(std::string(kGpsdDir) + "/isync.log"));
  int collisions = 0;
  for (size_t i = 1; i < frames.size(); ++i) {
    if (frames[i].text != "$PTNTA,20160203131539,2,T4,000000066,+107,3,0,3*18") continue;
    EXPECT_EQ(frames[i].status, FrameStatus::Ok);
    EXPECT_EQ(frames[i - 1].text, "$GPGSV,4,1,15,02,11,115,36,0");
    EXPECT_EQ(frames[i - 1].status, FrameStatus::Truncated);
    // The tail of the GSV after the injected packet has no start character: it is garbage and
    // must not appear in any frame (the next frame starts at the next '$').
    ASSERT_LT(i + 1, frames.size());
    EXPECT_EQ(frames[i + 1].text.rfind("$GPGSV,4,2,15", 0), 0u) << frames[i + 1].text;
    ++collisions;
  }
  EXPECT_EQ(collisions, 1);
}

TEST(NmeaGpsd, EverySentenceGpsdReportedDecodesToTheSameValues) {
  Counts c;
  int decoded_sentences = 0;
  for (const auto& log : gpsd_logs()) {
    const auto chk = read_chk(log + ".chk");
    std::map<int64_t, std::vector<Decodedcopy>> epochs;  // ms of day -> sentences so far
    std::optional<Gst> last_gst;
    for (size_t i = 0; i < chk.size(); ++i) {
      const auto& e = chk[i];
      const std::string where = log + ": " + e.sentence;
      const Decoded d = decode(e.sentence);
      // gpsd accepted every sentence of the .chk; none may fail to decode here.
      ASSERT_TRUE(d.ok()) << where << ": field " << d.field << ": " << d.reason;
      if (d.supported()) {
        ++decoded_sentences;
        if (auto t = message_time(d.message)) epochs[ms_of_day(*t)].push_back({e.sentence, d.message});
        if (auto* g = std::get_if<Gst>(&d.message)) last_gst = *g;
      }
      for (const auto& r : e.reports) {
        const std::string cls = r["class"];
        if (cls == "TPV") {
          if (!r.contains("time")) {
            // Before the date is known gpsd reports without time: compare with this sentence.
            if (d.supported()) check_position(where, d.message, r, c);
            continue;
          }
          Date date;
          int64_t ms = 0;
          ASSERT_TRUE(parse_iso(r["time"], date, ms)) << where << ": " << r["time"];
          const auto it = epochs.find(ms);
          ASSERT_NE(it, epochs.end()) << where << ": no decoded sentence has gpsd's time " << r["time"];
          ++c.tpv_time;
          int mode = 0;
          for (const auto& s : it->second) {
            const std::string w2 = where + " [epoch sentence " + s.text + "]";
            check_position(w2, s.message, r, c);
            if (auto sd = message_date(s.message)) {
              EXPECT_EQ(*sd, date) << w2;
              ++c.dates;
            }
            mode = std::max(mode, derived_mode(s.message));
            // gpsd's "status" from the GGA quality (gpsd: 1 fix (not printed), 2 DGPS, 3 RTK
            // fixed, 4 RTK float), for the codes present in these logs.
            if (auto* g = std::get_if<Gga>(&s.message); g && g->quality) {
              const int q = *g->quality;
              const int expected = q == 2 ? 2 : q == 4 ? 3 : q == 5 ? 4 : 1;
              if (q == 1 || q == 2 || q == 4 || q == 5) {
                EXPECT_EQ(r.value("status", 1), expected) << w2;
                ++c.tpv_status;
              }
            }
          }
          if (mode > 0) {
            EXPECT_EQ(mode, r["mode"].get<int>()) << where;
            ++c.tpv_mode;
          }
        } else if (cls == "GST") {
          if (!r.contains("time")) {
            ASSERT_TRUE(last_gst.has_value()) << where;
            check_gst(where, *last_gst, r, c);
            continue;
          }
          Date date;
          int64_t ms = 0;
          ASSERT_TRUE(parse_iso(r["time"], date, ms)) << where;
          const auto it = epochs.find(ms);
          ASSERT_NE(it, epochs.end()) << where << ": no GST with gpsd's time " << r["time"];
          int n = 0;
          for (const auto& s : it->second)
            if (auto* g = std::get_if<Gst>(&s.message)) {
              check_gst(where, *g, r, c);
              ++n;
            }
          EXPECT_GE(n, 1) << where << ": no GST sentence in the epoch";
        }
      }
    }
  }
  // The comparisons must actually have happened (a silent skip would pass anything).
  std::printf("TPV status %d; ", c.tpv_status);
  std::printf("decoded %d sentences; TPV time %d, lat/lon %d, altMSL %d, altHAE %d, mode %d, dates %d; GST %d\n",
              decoded_sentences, c.tpv_time, c.tpv_latlon, c.tpv_alt, c.tpv_hae, c.tpv_mode, c.dates, c.gst);
  EXPECT_GT(c.tpv_time, 250);
  EXPECT_GT(c.tpv_latlon, 500);
  EXPECT_GT(c.tpv_alt, 250);
  EXPECT_GT(c.tpv_hae, 250);
  EXPECT_GT(c.tpv_mode, 250);
  EXPECT_GT(c.tpv_status, 250);
  EXPECT_GT(c.dates, 300);
  EXPECT_GT(c.gst, 100);
}

TEST(NmeaGpsd, CorruptedCopiesOfAcceptedSentencesAreRejected) {
  // Every sentence gpsd accepted, with one character of the body changed: the checksum must catch
  // it (XOR catches every single-character change), so nothing corrupted is trusted.
  int n = 0;
  for (const auto& log : gpsd_logs()) {
    for (const auto& e : read_chk(log + ".chk")) {
      std::string s = e.sentence;
      const size_t star = s.rfind('*');
      ASSERT_NE(star, std::string::npos) << e.sentence;
      const size_t pos = 1 + (static_cast<size_t>(n) * 7) % (star - 1);
      s[pos] = s[pos] == '1' ? '2' : '1';
      const auto frames = frame_all(s + "\r\n");
      ASSERT_EQ(frames.size(), 1u) << s;
      EXPECT_EQ(frames[0].status, FrameStatus::BadChecksum) << s;
      ++n;
    }
  }
  EXPECT_GT(n, 1000);
}
