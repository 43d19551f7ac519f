#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "daq/log/reader.hpp"
#include "daq/log/writer.hpp"
#include "tests/unit/log/log_test_util.hpp"

using namespace trolley;
using namespace trolley::log;
using namespace trolley::log::testing;

namespace {
Manifest test_manifest() {
  Manifest m;
  m.run_name = "roundtrip";
  m.sources = {{0, "daemon", "daemon", nlohmann::json::object()},
               {1, "gnss", "nmea", {{"device", "/dev/ttyS0"}}}};
  m.config_snapshot = "[gnss]\ndevice = \"/dev/ttyS0\"\n";
  return m;
}
}  // namespace

TEST(WriterReader, RoundTripAcrossSegmentsBySize) {
  TempDir tmp("log-rt");
  const auto dir = tmp.path() / "run";
  WriterOptions opt;
  opt.segment_max_bytes = 64 << 10;  // many segments
  opt.buffer_bytes = 16 << 10;
  opt.fdatasync_interval = Duration::from_ms(-1);
  std::string err;
  auto w = RunWriter::create(dir, test_manifest(), opt, err);
  ASSERT_TRUE(w) << err;
  const uint64_t n = 5000;
  for (uint64_t i = 0; i < n; ++i) {
    const auto r = gen_record(1, i, 600);
    ASSERT_TRUE(w->append(r.header, r.payload));
  }
  // One record bigger than the write buffer goes out through writev.
  auto big = gen_record(1, n, 0);
  big.payload.assign(40 << 10, std::byte{0x5A});
  big.header.payload_len = static_cast<uint32_t>(big.payload.size());
  ASSERT_TRUE(w->append(big.header, big.payload));
  ASSERT_TRUE(w->close()) << w->error();
  const uint64_t segs = w->counters().segments;
  EXPECT_GT(segs, 10u);

  RunReader rd;
  ASSERT_TRUE(rd.open(dir, err)) << err;
  ASSERT_TRUE(rd.manifest_ok()) << rd.manifest_error();
  EXPECT_FALSE(rd.manifest().interrupted);
  EXPECT_EQ(rd.manifest().run_name, "roundtrip");
  ASSERT_EQ(rd.manifest().sources.size(), 2u);
  EXPECT_EQ(rd.manifest().sources[1].details["device"], "/dev/ttyS0");
  EXPECT_EQ(rd.manifest().segments.size(), segs);
  EXPECT_EQ(rd.segment_files().size(), segs);
  RecordView v;
  uint64_t i = 0;
  uint32_t last_seg = 0;
  while (rd.next(v)) {
    ASSERT_LE(i, n);
    if (i < n) {
      const auto r = gen_record(1, i, 600);
      ASSERT_TRUE(same(v.header, r.header)) << "record " << i;
      ASSERT_TRUE(std::equal(v.payload.begin(), v.payload.end(), r.payload.begin(), r.payload.end())) << i;
    } else {
      EXPECT_EQ(v.payload.size(), big.payload.size());
      EXPECT_TRUE(std::all_of(v.payload.begin(), v.payload.end(), [](std::byte b) { return b == std::byte{0x5A}; }));
    }
    EXPECT_GE(v.segment, last_seg);
    last_seg = v.segment;
    ++i;
  }
  EXPECT_EQ(i, n + 1);
  const auto st = rd.stats();
  EXPECT_TRUE(st.clean());
  EXPECT_EQ(st.good_records, n + 1);
  EXPECT_EQ(st.segments, segs);
  // Every segment respects the size limit, except one holding a single oversized record.
  for (const auto& f : rd.segment_files()) {
    const auto sz = std::filesystem::file_size(f);
    EXPECT_TRUE(sz <= opt.segment_max_bytes || sz > (40u << 10)) << f;
  }
}

TEST(WriterReader, RotatesByRecordTime) {
  TempDir tmp("log-rot");
  WriterOptions opt;
  opt.segment_max_duration = Duration::from_s(10);
  std::string err;
  auto w = RunWriter::create(tmp.path() / "run", test_manifest(), opt, err);
  ASSERT_TRUE(w) << err;
  // One record per second for 35 s: segments start at t = 0, 10, 20, 30.
  for (int s = 0; s < 35; ++s) {
    RecordHeader h;
    h.type = RecordType::Marker;
    h.sequence = static_cast<uint64_t>(s);
    h.host_time = HostTime::from_ns(int64_t{s} * 1'000'000'000 + 5);
    ASSERT_TRUE(w->append(h, {}));
  }
  ASSERT_TRUE(w->close());
  ASSERT_EQ(w->manifest().segments.size(), 4u);
  EXPECT_EQ(w->manifest().segments[0].records, 10u);
  EXPECT_EQ(w->manifest().segments[3].records, 5u);
  RunReader rd;
  ASSERT_TRUE(rd.open(tmp.path() / "run", err));
  RecordView v;
  int count = 0;
  while (rd.next(v)) {
    EXPECT_EQ(v.segment, static_cast<uint32_t>(count / 10));
    ++count;
  }
  EXPECT_EQ(count, 35);
  EXPECT_TRUE(rd.stats().clean());
}

TEST(WriterReader, RefusesNonEmptyRunDirectory) {
  TempDir tmp("log-exists");
  std::ofstream(tmp.path() / "something") << "x";
  std::string err;
  EXPECT_FALSE(RunWriter::create(tmp.path(), test_manifest(), {}, err));
  EXPECT_NE(err.find("not empty"), std::string::npos) << err;
}

TEST(WriterReader, UnclosedRunIsMarkedInterruptedButReadable) {
  TempDir tmp("log-unclosed");
  const auto dir = tmp.path() / "run";
  std::string err;
  {
    WriterOptions opt;
    auto w = RunWriter::create(dir, test_manifest(), opt, err);
    ASSERT_TRUE(w);
    for (uint64_t i = 0; i < 100; ++i) {
      const auto r = gen_record(2, i);
      ASSERT_TRUE(w->append(r.header, r.payload));
    }
    ASSERT_TRUE(w->flush());
    // Simulate a crash: the manifest written at start stays; release without close by copying
    // the directory state now.
    std::filesystem::copy(dir, tmp.path() / "crashed", std::filesystem::copy_options::recursive);
  }
  RunReader rd;
  ASSERT_TRUE(rd.open(tmp.path() / "crashed", err));
  ASSERT_TRUE(rd.manifest_ok());
  EXPECT_TRUE(rd.manifest().interrupted);
  RecordView v;
  uint64_t n = 0;
  while (rd.next(v)) ++n;
  EXPECT_EQ(n, 100u);
  EXPECT_TRUE(rd.stats().clean());
}
