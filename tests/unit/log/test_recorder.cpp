// Recorder: several producer threads, each with its own RingSink, one Recorder thread, one
// RunWriter. Everything pushed (or reported lost by a Gap record) must be in the log, in each
// source's order.
#include <gtest/gtest.h>

#include <map>
#include <thread>

#include "daq/log/recorder.hpp"
#include "daq/log/summary.hpp"
#include "tests/unit/log/log_test_util.hpp"

using namespace trolley;
using namespace trolley::log;
using namespace trolley::log::testing;

TEST(Recorder, ThreeProducersIntoOneRunInPerSourceOrder) {
  TempDir tmp("log-recorder");
  const auto dir = tmp.path() / "run";
  std::string err;
  WriterOptions wo;
  wo.segment_max_bytes = 1 << 20;
  auto w = RunWriter::create(dir, Manifest{}, wo, err);
  ASSERT_TRUE(w) << err;
  // Source 1 gets a small ring so that it surely loses records.
  RingSink s1(1, 4 << 10), s2(2, 1 << 20), s3(3, 1 << 20);
  Recorder rec(*w, {&s1, &s2, &s3}, RecorderOptions{64, Duration::from_us(200)});
  rec.start();
  const uint64_t n = 60'000;
  auto produce = [n](RingSink& s, size_t len) {
    std::vector<std::byte> p(len);
    for (uint64_t i = 0; i < n; ++i) {
      for (size_t k = 0; k < len; ++k) p[k] = std::byte(static_cast<uint8_t>(i + k));
      (void)s.push(RecordType::RawBytes, HostTime::from_ns(static_cast<int64_t>(i)), p);
      if (i % 1000 == 999) std::this_thread::yield();
    }
  };
  std::thread t1(produce, std::ref(s1), 200), t2(produce, std::ref(s2), 16), t3(produce, std::ref(s3), 64);
  t1.join();
  t2.join();
  t3.join();
  // A last record on source 1 (retried) forces its pending Gap record out.
  // On a loaded machine any ring may overflow; a last record (retried) on every source forces
  // out its pending Gap record.
  std::map<uint16_t, uint64_t> marker_attempts;
  for (RingSink* s : {&s1, &s2, &s3})
    while (s->gap_pending()) {
      ++marker_attempts[s->source()];
      if (s->push(RecordType::Marker, HostTime::from_ns(static_cast<int64_t>(n)), {})) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  rec.stop();
  ASSERT_TRUE(w->close()) << w->error();
  const auto rc = rec.counters();
  EXPECT_EQ(rc.discarded_records, 0u);

  RunReader rd;
  ASSERT_TRUE(rd.open(dir, err));
  std::map<uint16_t, uint64_t> next_seq;
  std::map<uint16_t, uint64_t> data_records;
  RecordView v;
  uint64_t order_errors = 0, content_errors = 0;
  while (rd.next(v)) {
    auto& e = next_seq[v.header.source];
    if (v.header.sequence < e) ++order_errors;
    e = v.header.sequence + 1;
    if (v.header.type == RecordType::RawBytes) {
      ++data_records[v.header.source];
      const auto i = static_cast<uint64_t>(v.header.host_time.ns());
      for (size_t k = 0; k < v.payload.size(); ++k)
        if (v.payload[k] != std::byte(static_cast<uint8_t>(i + k))) {
          ++content_errors;
          break;
        }
    }
  }
  EXPECT_EQ(order_errors, 0u);
  EXPECT_EQ(content_errors, 0u);
  EXPECT_EQ(rc.records, s1.counters().pushed_records + s2.counters().pushed_records + s3.counters().pushed_records);
  // Whatever source 1 lost is accounted for by its Gap records; the summary checks the sequence
  // jumps against them.
  rd = RunReader();
  ASSERT_TRUE(rd.open(dir, err));
  const auto sum = summarize(rd);
  EXPECT_EQ(sum.verdict, Verdict::Clean) << (sum.problems.empty() ? "" : sum.problems[0]);
  for (uint16_t id : {uint16_t{1}, uint16_t{2}, uint16_t{3}}) {
    const auto& src = sum.sources.at(id);
    const RingSink& sink = id == 1 ? s1 : id == 2 ? s2 : s3;
    EXPECT_EQ(src.gap_lost_records, sink.counters().lost_records) << id;
    // Offered: n raw records + the marker attempts; each was either logged or reported lost.
    const auto m = src.records_by_type.find(static_cast<uint16_t>(RecordType::Marker));
    const uint64_t markers = m == src.records_by_type.end() ? 0 : m->second;
    EXPECT_EQ(data_records[id] + markers + src.gap_lost_records, n + marker_attempts[id]) << id;
  }
  EXPECT_GT(sum.sources.at(1).gap_lost_records, 0u) << "the small ring must overflow for the test to mean anything";
}
