// Reader robustness: flipped bytes, spliced garbage, truncation at every offset, damaged segment
// headers, missing segments. The expectation is computed from the clean layout (record offsets
// and sizes) and the damage applied, never from the reader's own output on damaged input.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <random>
#include <set>

#include "daq/log/reader.hpp"
#include "daq/log/writer.hpp"
#include "tests/unit/log/log_test_util.hpp"

using namespace trolley;
using namespace trolley::log;
using namespace trolley::log::testing;

namespace {
constexpr uint64_t kSeed = 5;

struct Layout {
  std::vector<std::byte> image;           ///< one segment file
  std::vector<std::pair<size_t, size_t>> records;  ///< offset, encoded size, by sequence
};

/// Writes `n` generated records into one segment and returns the file image and record layout
/// (the layout is computed from encoded_size, independent of the reader).
Layout make_segment(const TempDir& tmp, uint64_t n) {
  Layout l;
  std::string err;
  const auto dir = tmp.path() / "clean";
  auto w = RunWriter::create(dir, Manifest{}, {}, err);
  EXPECT_TRUE(w) << err;
  size_t off = kSegmentHeaderSize;
  for (uint64_t i = 0; i < n; ++i) {
    const auto r = gen_record(kSeed, i);
    EXPECT_TRUE(w->append(r.header, r.payload));
    l.records.emplace_back(off, encoded_size(r.payload.size()));
    off += encoded_size(r.payload.size());
  }
  EXPECT_TRUE(w->close());
  std::ifstream in(dir / segment_file_name(0), std::ios::binary);
  std::vector<char> raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  l.image.resize(raw.size());
  std::memcpy(l.image.data(), raw.data(), raw.size());
  EXPECT_EQ(l.image.size(), off);
  return l;
}

/// Parses and returns the sequences of good records, checking that each is byte-exact.
std::set<uint64_t> parse(std::span<const std::byte> img, ReadStats& st, uint64_t& wrong) {
  SegmentParser p(img);
  RecordView v;
  std::set<uint64_t> seen;
  wrong = 0;
  while (p.next(v)) {
    const auto r = gen_record(kSeed, v.header.sequence);
    if (!same(v.header, r.header) || !std::equal(v.payload.begin(), v.payload.end(), r.payload.begin(), r.payload.end()))
      ++wrong;
    seen.insert(v.header.sequence);
  }
  st = p.stats();
  return seen;
}
}  // namespace

TEST(Corruption, FlippedBytesAreCountedAndEveryUndamagedRecordIsRecovered) {
  TempDir tmp("log-flip");
  const auto l = make_segment(tmp, 1000);
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 40; ++trial) {
    auto img = l.image;
    const int flips = 1 + trial % 8;
    std::set<uint64_t> damaged;
    for (int f = 0; f < flips; ++f) {
      const size_t at = kSegmentHeaderSize + rng() % (img.size() - kSegmentHeaderSize);
      img[at] ^= std::byte(static_cast<uint8_t>(1 + rng() % 255));
      for (uint64_t s = 0; s < l.records.size(); ++s)
        if (at >= l.records[s].first && at < l.records[s].first + l.records[s].second) damaged.insert(s);
    }
    ReadStats st;
    uint64_t wrong = 0;
    const auto seen = parse(img, st, wrong);
    std::set<uint64_t> expect;
    for (uint64_t s = 0; s < l.records.size(); ++s)
      if (!damaged.count(s)) expect.insert(s);
    EXPECT_EQ(wrong, 0u) << "trial " << trial;
    EXPECT_EQ(seen, expect) << "trial " << trial;
    EXPECT_GE(st.corrupt_spans, 1u);
    EXPECT_LE(st.corrupt_spans, damaged.size());
    // Damaged bytes = exactly the damaged records (adjacent ones merge into one span), unless
    // the last record is damaged, which then reads as a truncated tail or corruption.
    uint64_t dmg_bytes = 0;
    for (auto s : damaged) dmg_bytes += l.records[s].second;
    EXPECT_EQ(st.corrupt_bytes + st.truncated_tail_bytes, dmg_bytes) << "trial " << trial;
  }
}

TEST(Corruption, SplicedGarbageIncludingFakeSyncMarkers) {
  TempDir tmp("log-splice");
  const auto l = make_segment(tmp, 500);
  std::mt19937_64 rng(2);
  // Garbage with embedded sync markers followed by plausible and implausible lengths.
  std::vector<std::byte> garbage(3000);
  for (auto& b : garbage) b = std::byte(static_cast<uint8_t>(rng()));
  const uint32_t sync = kSyncMarker;
  for (size_t at : {0u, 100u, 777u, 2000u}) {
    std::memcpy(garbage.data() + at, &sync, 4);
    const uint32_t len = at == 777 ? 100000u : 50u;  // one points past the splice
    std::memcpy(garbage.data() + at + 12, &len, 4);
  }
  // (a) between records 100 and 101;
  {
    auto img = l.image;
    img.insert(img.begin() + static_cast<std::ptrdiff_t>(l.records[101].first), garbage.begin(), garbage.end());
    ReadStats st;
    uint64_t wrong = 0;
    const auto seen = parse(img, st, wrong);
    EXPECT_EQ(wrong, 0u);
    EXPECT_EQ(seen.size(), 500u);
    EXPECT_EQ(st.corrupt_spans, 1u);
    EXPECT_EQ(st.corrupt_bytes, garbage.size());
    EXPECT_EQ(st.truncated_tail_bytes, 0u);
  }
  // (b) in the middle of record 300: that record is lost, all others recovered.
  {
    auto img = l.image;
    const size_t at = l.records[300].first + l.records[300].second / 2;
    img.insert(img.begin() + static_cast<std::ptrdiff_t>(at), garbage.begin(), garbage.end());
    ReadStats st;
    uint64_t wrong = 0;
    const auto seen = parse(img, st, wrong);
    EXPECT_EQ(wrong, 0u);
    EXPECT_EQ(seen.size(), 499u);
    EXPECT_FALSE(seen.count(300));
    EXPECT_EQ(st.corrupt_spans, 1u);
    EXPECT_EQ(st.corrupt_bytes, garbage.size() + l.records[300].second);
  }
  // (c) garbage instead of the whole file body: no records, no crash, every byte accounted for.
  {
    std::vector<std::byte> img(l.image.begin(), l.image.begin() + kSegmentHeaderSize);
    img.insert(img.end(), garbage.begin(), garbage.end());
    ReadStats st;
    uint64_t wrong = 0;
    const auto seen = parse(img, st, wrong);
    EXPECT_TRUE(seen.empty());
    EXPECT_EQ(st.corrupt_bytes + st.truncated_tail_bytes, garbage.size());
  }
}

TEST(Corruption, TruncationAtEveryOffsetOfTheLastRecordsIsATailNotCorruption) {
  TempDir tmp("log-trunc");
  const auto l = make_segment(tmp, 60);
  const size_t from = l.records[56].first;
  for (size_t len = from; len <= l.image.size(); ++len) {
    ReadStats st;
    uint64_t wrong = 0;
    const auto seen = parse(std::span(l.image).first(len), st, wrong);
    // Expected: the records that end at or before len, and the rest of len as the tail.
    uint64_t whole = 0;
    size_t end = kSegmentHeaderSize;
    for (const auto& [off, size] : l.records)
      if (off + size <= len) {
        ++whole;
        end = off + size;
      }
    ASSERT_EQ(wrong, 0u) << len;
    ASSERT_EQ(seen.size(), whole) << len;
    ASSERT_EQ(st.corrupt_spans, 0u) << len;
    ASSERT_EQ(st.truncated_tail_bytes, len - end) << len;
  }
  // A segment cut inside its own header.
  for (size_t len = 1; len < kSegmentHeaderSize; ++len) {
    ReadStats st;
    uint64_t wrong = 0;
    EXPECT_TRUE(parse(std::span(l.image).first(len), st, wrong).empty());
    EXPECT_EQ(st.truncated_tail_bytes, len);
    EXPECT_EQ(st.corrupt_spans, 0u);
  }
}

TEST(Corruption, DamagedSegmentHeaderStillYieldsAllRecords) {
  TempDir tmp("log-seghdr");
  const auto l = make_segment(tmp, 100);
  auto img = l.image;
  img[9] ^= std::byte{0x40};  // segment_index byte: header CRC fails
  ReadStats st;
  uint64_t wrong = 0;
  const auto seen = parse(img, st, wrong);
  EXPECT_EQ(seen.size(), 100u);
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(st.bad_segment_headers, 1u);
  EXPECT_FALSE(st.clean());
}

TEST(Corruption, RunWithMissingAndDamagedSegments) {
  TempDir tmp("log-run");
  const auto dir = tmp.path() / "run";
  WriterOptions opt;
  opt.segment_max_bytes = 16 << 10;
  std::string err;
  auto w = RunWriter::create(dir, Manifest{}, opt, err);
  ASSERT_TRUE(w) << err;
  for (uint64_t i = 0; i < 1000; ++i) {
    const auto r = gen_record(kSeed, i);
    ASSERT_TRUE(w->append(r.header, r.payload));
  }
  ASSERT_TRUE(w->close());
  const auto& segs = w->manifest().segments;
  ASSERT_GT(segs.size(), 5u);
  const uint64_t lost = segs[2].records;
  std::filesystem::remove(dir / segs[2].file);
  // And the last one is cut in half (its records after the cut are lost to truncation).
  const auto last = dir / segs.back().file;
  std::filesystem::resize_file(last, std::filesystem::file_size(last) / 2);
  RunReader rd;
  ASSERT_TRUE(rd.open(dir, err));
  RecordView v;
  uint64_t n = 0;
  while (rd.next(v)) ++n;
  const auto st = rd.stats();
  EXPECT_EQ(st.missing_segments, 1u);
  EXPECT_EQ(st.corrupt_spans, 0u);
  EXPECT_GT(st.truncated_tail_bytes, 0u);
  EXPECT_LT(n, 1000u - lost);
  EXPECT_GT(n, 1000u - lost - segs.back().records);
  bool reported = false;
  for (const auto& i : rd.issues())
    if (i.kind == ReadIssue::Kind::MissingSegment && i.segment == 2) reported = true;
  EXPECT_TRUE(reported);
}
