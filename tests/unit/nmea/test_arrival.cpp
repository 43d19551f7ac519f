// One NMEA arrival time live and offline: gpsd sample streams are delivered to the NmeaDriver in
// reads that split every sentence at every byte position (one run per position); the RawBytes
// the driver logged are written as a run and loaded by the offline loader
// (processing/pipeline/load.cpp). Every time message and every fix must carry the same host
// time on both sides, and that time is the one of the read holding the sentence's '$'.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <thread>
#include <unistd.h>

#include "daq/log/writer.hpp"
#include "drivers/nmea/arrival.hpp"
#include "drivers/nmea/nmea_driver.hpp"
#include "processing/pipeline/load.hpp"
#include "tests/unit/nmea/fake_stream.hpp"
#include "tests/unit/nmea/nmea_test_util.hpp"
#include "timing/utc.hpp"

using namespace trolley;
using namespace trolley::nmea;
namespace fs = std::filesystem;

namespace {

constexpr uint64_t kBaud = 115200;
// 2020-03-18 00:08:20 UTC: dates the time-of-day-only sentences of 2010..2030 samples unmoved.
const UnixTime kStart = UnixTime::from_ns(1584490100LL * 1000000000LL);

/// Read boundaries: `split` bytes after every start character, where the sentence is longer.
std::vector<size_t> boundaries(const std::string& data, size_t split) {
  std::vector<size_t> b;
  for (size_t i = 0; i < data.size(); ++i)
    if ((data[i] == '$' || data[i] == '!') && i + split < data.size() && (b.empty() || i + split > b.back()))
      b.push_back(i + split);
  b.push_back(data.size());
  return b;
}

/// First-byte time of read k starting at stream offset `off`: the line position at the char time
/// plus a latency that differs from read to read (0..997 µs), so that dating a sentence from
/// another read than the one holding its '$' gives another time.
HostTime read_time(size_t k, size_t off) {
  return HostTime::from_ns(1000000000000LL) + line_char_time(kBaud) * static_cast<int64_t>(off) +
         Duration::from_us(static_cast<int64_t>((k * 7919) % 997));
}

struct Times {
  std::vector<std::pair<GpsTime, HostTime>> messages;  ///< reported second, arrival
  std::vector<HostTime> fixes;
};

Times run_live(const std::string& data, size_t split, std::vector<test::Rec>& raw) {
  std::deque<test::FakeStream::Step> script;
  size_t off = 0;
  for (const size_t end : boundaries(data, split)) {
    script.push_back({test::FakeStream::Step::Data, data.substr(off, end - off), read_time(script.size(), off)});
    off = end;
  }
  test::FakeStream stream(std::move(script));
  test::RecordingSink sink;
  NmeaDriverConfig cfg;
  cfg.char_time = line_char_time(kBaud);
  cfg.read_timeout = Duration::from_ms(5);
  cfg.gps_source = 1;
  cfg.reference = timing::gps_from_unix(kStart);
  NmeaDriver driver(stream, sink, cfg);
  {
    std::jthread t([&](std::stop_token st) { driver.run(st); });
    stream.wait_done();
  }
  Times out;
  for (auto& r : sink.all()) {
    if (r.type == log::RecordType::TimeMessage) {
      log::TimeMessage m;
      EXPECT_TRUE(log::TimeMessage::decode(r.payload, m));
      out.messages.emplace_back(m.reported, r.host);
    } else if (r.type == log::RecordType::GpsFix) {
      out.fixes.push_back(r.host);
    } else if (r.type == log::RecordType::RawBytes) {
      raw.push_back(std::move(r));
    }
  }
  return out;
}

Times run_offline(const std::vector<test::Rec>& raw, const fs::path& dir) {
  log::Manifest m;
  m.run_name = "arrival";
  m.start_unix = kStart;
  m.sources = {{1, "gps", "nmea-gps", nlohmann::json{{"baud", kBaud}}}};
  std::string err;
  {
    auto w = log::RunWriter::create(dir, m, {}, err);
    EXPECT_TRUE(w) << err;
    if (!w) return {};
    uint64_t seq = 0;
    for (const auto& r : raw) {
      log::RecordHeader h;
      h.type = r.type;
      h.source = 1;
      h.sequence = seq++;
      h.host_time = r.host;
      EXPECT_TRUE(w->append(h, r.payload));
    }
    EXPECT_TRUE(w->close("test"));
  }
  pipeline::RawRun run;
  EXPECT_TRUE(pipeline::load_run(dir, run, err)) << err;
  Times out;
  for (const auto& t : run.time_messages) out.messages.emplace_back(t.reported, t.arrival);
  for (const auto& e : run.gnss) out.fixes.push_back(e.arrival);
  return out;
}

class Arrival : public ::testing::TestWithParam<const char*> {};

TEST_P(Arrival, LiveDriverAndOfflineLoaderAgreeForEverySplitPosition) {
  const std::string data = test::read_file(std::string("tests/data/external/gpsd/") + GetParam());
  ASSERT_FALSE(data.empty()) << GetParam();
  const fs::path base =
      fs::temp_directory_path() / ("trolley-arrival-" + std::to_string(::getpid()) + "-" + GetParam());
  fs::remove_all(base);
  size_t compared = 0;
  for (size_t split = 1; split <= kMaxSentenceChars + 2; ++split) {
    SCOPED_TRACE("split " + std::to_string(split));
    std::vector<test::Rec> raw;
    const Times live = run_live(data, split, raw);
    const Times offline = run_offline(raw, base / std::to_string(split));
    // Offline drops what arrives before the receiver's first dated sentence (load.hpp); the rest
    // is the live sequence's tail, element by element.
    ASSERT_FALSE(offline.messages.empty());
    ASSERT_LE(offline.messages.size(), live.messages.size());
    ASSERT_LE(offline.fixes.size(), live.fixes.size());
    const size_t dm = live.messages.size() - offline.messages.size();
    for (size_t i = 0; i < offline.messages.size(); ++i) {
      ASSERT_EQ(offline.messages[i].first.ns(), live.messages[dm + i].first.ns()) << i;
      ASSERT_EQ(offline.messages[i].second.ns(), live.messages[dm + i].second.ns()) << i;
    }
    const size_t df = live.fixes.size() - offline.fixes.size();
    for (size_t i = 0; i < offline.fixes.size(); ++i) ASSERT_EQ(offline.fixes[i].ns(), live.fixes[df + i].ns()) << i;
    compared += offline.messages.size();
  }
  fs::remove_all(base);
  EXPECT_GT(compared, 0u);
}

INSTANTIATE_TEST_SUITE_P(Gpsd, Arrival, ::testing::Values("isync.log", "nmea-rtk.log"));

TEST(Arrival, ASplitSentenceIsDatedByTheReadHoldingItsStart) {
  // "$GPZDA..." split after 3 bytes: the '$' is byte 2 of read 1 (after "\r\n"); read 2's own
  // time (a late read) must not matter.
  const std::string a = "\r\n$GP";
  const std::string b = "ZDA,201824.00,18,03,2020,00,00*61\r\n";
  TimedFramer tf(Duration::from_ns(86806));
  std::vector<HostTime> got;
  auto on = [&](const Frame& f, HostTime t) {
    EXPECT_EQ(f.status, FrameStatus::Ok) << f.text;
    got.push_back(t);
  };
  tf.feed(HostTime::from_ns(1000000), std::as_bytes(std::span(a.data(), a.size())), on);
  tf.feed(HostTime::from_ns(9000000), std::as_bytes(std::span(b.data(), b.size())), on);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].ns(), 1000000 + 2 * 86806);
}

TEST(Arrival, LineCharTimeIsTheSerialPortsRounding) {
  // 10 bits / 9600 Bd = 1.0416667 ms; 10 / 115 200 = 86.8056 µs (rounded to the nearest ns).
  EXPECT_EQ(line_char_time(9600).ns(), 1041667);
  EXPECT_EQ(line_char_time(115200).ns(), 86806);
  EXPECT_EQ(line_char_time(0).ns(), 0);
}

}  // namespace
