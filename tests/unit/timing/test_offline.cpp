// Offline two-sided re-timing against synthetic truth (same scenario as the live test).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "timing/clock_model.hpp"
#include "timing/offline.hpp"
#include "timing/synthetic.hpp"

using namespace trolley;
using namespace trolley::timing;

namespace {
void split(const SyntheticRun& run, std::vector<OfflinePulse>& p, std::vector<TimeMessageIn>& m) {
  for (const auto& e : run.events) {
    if (e.kind == SyntheticEvent::Pulse)
      p.push_back({e.edge.t_host, e.edge.source_sequence, true, e.edge.conversion_uncertainty});
    if (e.kind == SyntheticEvent::Message) m.push_back(e.message);
  }
}
std::map<AnomalyKind, int64_t> count(const OfflineTimeline& tl) {
  std::map<AnomalyKind, int64_t> c;
  for (const auto& a : tl.anomalies()) c[a.kind] += a.count;
  return c;
}
}  // namespace

TEST(TimingOffline, TwoSidedBeatsLiveAndBoundsCover) {
  SyntheticConfig sc;
  sc.outlier_fraction = 0.002;
  const SyntheticRun run = make_synthetic_run(sc);
  std::vector<OfflinePulse> pulses;
  std::vector<TimeMessageIn> msgs;
  split(run, pulses, msgs);
  const OfflineTimeline tl = OfflineTimeline::build(pulses, msgs);

  // Live, on the same records (only where the live model has a time).
  ClockDiscipline cd;
  double live2 = 0, off2 = 0;
  size_t n = 0, off_known = 0, covered = 0, records = 0;
  double outage_max_err = 0;
  const HostTime out_a = run.host_of(sc.gps0 + sc.outage_start), out_b = out_a + sc.outage_length;
  for (const auto& e : run.events) {
    if (e.kind == SyntheticEvent::Pulse) cd.on_pps(e.edge);
    if (e.kind == SyntheticEvent::Message) cd.on_time_message(e.message.arrival, e.message.reported, e.message.kind);
    (void)cd.poll(e.t);
    if (e.kind != SyntheticEvent::Record) continue;
    ++records;
    const GpsTime truth = run.truth(e.t);
    const auto o = tl.at(e.t);
    if (o) {
      ++off_known;
      const double err = static_cast<double>((o->gps - truth).ns());
      if (std::fabs(err) <= static_cast<double>(o->bound.ns())) ++covered;
      if (e.t > out_a && e.t < out_b) outage_max_err = std::max(outage_max_err, std::fabs(err));
    }
    const Stamp s = cd.to_gps(e.t);
    if (s.state == ClockState::Locked && o) {
      const double le = static_cast<double>((s.gps - truth).ns());
      const double oe = static_cast<double>((o->gps - truth).ns());
      live2 += le * le;
      off2 += oe * oe;
      ++n;
    }
  }
  const double live_rms = std::sqrt(live2 / static_cast<double>(n));
  const double off_rms = std::sqrt(off2 / static_cast<double>(n));
  std::printf("offline RMS %.0f ns vs live %.0f ns over %zu records; offline coverage %.4f; outage max err %.0f ns\n",
              off_rms, live_rms, n, static_cast<double>(covered) / static_cast<double>(off_known), outage_max_err);
  ASSERT_GT(n, records / 2);
  EXPECT_LE(off_rms, live_rms);
  EXPECT_EQ(off_known, records);  // every record gets a time
  EXPECT_GE(static_cast<double>(covered), 0.99 * static_cast<double>(off_known));
  EXPECT_LT(outage_max_err, 5000.0);  // interpolated across the 30 s gap, constant drift
  // Anomalies: the outage and random misses are reported; the spikes are found.
  auto c = count(tl);
  int64_t missed_truth = 0, spikes = 0;
  for (size_t i = 1; i < pulses.size(); ++i) missed_truth += static_cast<int64_t>(pulses[i].sequence - pulses[i - 1].sequence - 1);
  for (const auto& e : run.events) spikes += e.outlier ? 1 : 0;
  EXPECT_EQ(c[AnomalyKind::MissedPulses], missed_truth);
  EXPECT_GE(missed_truth, 30);
  EXPECT_GE(c[AnomalyKind::OutlierPulse], spikes * 3 / 4);
  EXPECT_LE(c[AnomalyKind::OutlierPulse], spikes + 3);
  EXPECT_EQ(c[AnomalyKind::OffsetStep], 0);
  EXPECT_EQ(tl.summary().segments, 1u);
  EXPECT_NEAR(tl.summary().drift_ppm, -35.0, 0.05);
  EXPECT_GE(tl.summary().longest_gap, Duration::from_s(30));
}

TEST(TimingOffline, ReportsDoubleWrongSecondAndOffsetStep) {
  std::vector<OfflinePulse> p;
  std::vector<TimeMessageIn> m;
  const HostTime h0 = HostTime::from_ns(5000000000);
  const GpsTime g0 = GpsTime::from_ns(1400000000LL * 1000000000LL);
  for (int k = 0; k < 200; ++k) {
    HostTime h = h0 + Duration::from_s(k);
    if (k >= 120) h += Duration::from_ms(2);  // offset step of 2 ms at pulse 120
    p.push_back({h, static_cast<uint64_t>(k + 1), true, {}});
    if (k == 50) p.push_back({h + Duration::from_ms(60), static_cast<uint64_t>(k + 1000), true, {}});  // double
    GpsTime g = g0 + Duration::from_s(k);
    if (k == 80) g += Duration::from_s(1);  // one wrong second
    m.push_back({h + Duration::from_ms(200), g, TimeMessageKind::Zda});
  }
  const OfflineTimeline tl = OfflineTimeline::build(p, m);
  auto c = count(tl);
  EXPECT_EQ(c[AnomalyKind::DoublePulse], 1);
  EXPECT_EQ(c[AnomalyKind::WrongSecond], 1);
  EXPECT_EQ(c[AnomalyKind::OffsetStep], 1);
  EXPECT_EQ(c[AnomalyKind::OutlierPulse], 0);  // the pairs right after the step are not outliers
  EXPECT_EQ(tl.summary().segments, 2u);
  // Times on both sides of the step follow their own pulses (no fit across the step).
  const auto a = tl.at(h0 + Duration::from_ms(119500));
  const auto b = tl.at(h0 + Duration::from_ms(120500) + Duration::from_ms(2));
  ASSERT_TRUE(a && b);
  EXPECT_LE(std::llabs((a->gps - (g0 + Duration::from_ms(119500))).ns()), a->bound.ns());
  EXPECT_LE(std::llabs((b->gps - (g0 + Duration::from_ms(120500))).ns()), b->bound.ns());
  EXPECT_LT(a->bound, Duration::from_us(100));
  // Far outside the run: unknown.
  EXPECT_FALSE(tl.at(h0 - Duration::from_s(1000)));
  EXPECT_TRUE(tl.at(h0 - Duration::from_s(10)));
}

TEST(TimingOffline, EmptyInputGivesNoTimes) {
  const OfflineTimeline tl = OfflineTimeline::build({}, {});
  EXPECT_FALSE(tl.at(HostTime::from_ns(1)));
  EXPECT_EQ(tl.summary().pairs, 0u);
}
