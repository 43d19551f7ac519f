// Live clock model against synthetic pulses with known truth (timing/synthetic.hpp): +35 ppm
// host drift, 2 us Gaussian PPS jitter, 0.1 % outlier pulses, 0.3 % missed pulses, one 30 s
// outage. Thresholds are the acceptance figures.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cmath>
#include <thread>
#include <vector>

#include "timing/clock_model.hpp"
#include "timing/synthetic.hpp"

using namespace trolley;
using namespace trolley::timing;

namespace {
struct LiveEval {
  std::vector<double> locked_err_ns;
  double holdover30_err_ns = NAN, holdover30_bound_ns = NAN;
  size_t known = 0, covered = 0, records = 0;
  int steps = 0;
  std::vector<ClockState> transitions;
};

LiveEval replay(const SyntheticRun& run, ClockDiscipline& cd) {
  LiveEval ev;
  HostTime outage_last_pulse;
  const HostTime outage_begin = run.host_of(run.cfg.gps0 + run.cfg.outage_start);
  for (const auto& e : run.events) {
    switch (e.kind) {
      case SyntheticEvent::Pulse:
        cd.on_pps(e.edge);
        if (e.t < outage_begin) outage_last_pulse = e.t;
        break;
      case SyntheticEvent::Message: cd.on_time_message(e.message.arrival, e.message.reported, e.message.kind); break;
      case SyntheticEvent::Record: {
        ++ev.records;
        const Stamp s = cd.to_gps(e.t);
        if (!s.known()) break;
        ++ev.known;
        const double err = static_cast<double>((s.gps - run.truth(e.t)).ns());
        if (std::fabs(err) <= static_cast<double>(s.bound.ns())) ++ev.covered;
        if (s.state == ClockState::Locked) ev.locked_err_ns.push_back(err);
        // The record ~30 s into the outage.
        if (std::isnan(ev.holdover30_err_ns) && s.state == ClockState::Holdover &&
            e.t - outage_last_pulse >= Duration::from_s(30)) {
          ev.holdover30_err_ns = err;
          ev.holdover30_bound_ns = static_cast<double>(s.bound.ns());
        }
        break;
      }
    }
    if (auto u = cd.poll(e.t)) {
      if (u->step) ++ev.steps;
      if (ev.transitions.empty() || ev.transitions.back() != u->state) ev.transitions.push_back(u->state);
    }
  }
  return ev;
}
double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? NAN : std::sqrt(s / static_cast<double>(v.size()));
}
}  // namespace

TEST(TimingClockModel, SyntheticScenarioMeetsAccuracyTargets) {
  SyntheticConfig sc;
  sc.outlier_fraction = 0.002;  // a few more than 0.1 % so that a 20 min run surely has some
  const SyntheticRun run = make_synthetic_run(sc);
  int outliers = 0;
  for (const auto& e : run.events) outliers += e.outlier ? 1 : 0;
  ASSERT_GE(outliers, 1);
  ClockDiscipline cd;
  const LiveEval ev = replay(run, cd);
  std::printf("live locked RMS %.0f ns over %zu records, holdover 30 s error %.0f ns bound %.0f ns, coverage %.4f\n",
              rms(ev.locked_err_ns), ev.locked_err_ns.size(), ev.holdover30_err_ns, ev.holdover30_bound_ns,
              static_cast<double>(ev.covered) / static_cast<double>(ev.known));
  ASSERT_GT(ev.locked_err_ns.size(), ev.records / 2);
  EXPECT_LE(rms(ev.locked_err_ns), 5000.0);  // live RMS <= 5 us
  ASSERT_FALSE(std::isnan(ev.holdover30_err_ns));
  EXPECT_LE(std::fabs(ev.holdover30_err_ns), ev.holdover30_bound_ns);
  EXPECT_LE(std::fabs(ev.holdover30_err_ns), 1e6);  // <= 1 ms
  EXPECT_LE(ev.holdover30_bound_ns, 1e6);
  EXPECT_GE(static_cast<double>(ev.covered), 0.99 * static_cast<double>(ev.known));
  EXPECT_EQ(ev.steps, 0);  // nothing in the scenario justifies a step
  const auto st = cd.status(run.events.back().t);
  EXPECT_NEAR(st.drift_ppm, -35.0 / (1 + 35e-6), 0.05);  // GPS runs slower than the host by 35 ppm
  EXPECT_GE(st.rejected_hard + st.rejected_mad, static_cast<uint64_t>(outliers) / 2);
  EXPECT_GT(st.jitter_rms_ns, 1000.0);
  EXPECT_LT(st.jitter_rms_ns, 3000.0);
  // FREE -> LOCKING -> LOCKED -> HOLDOVER -> LOCKED (the outage) as logged transitions.
  std::vector<ClockState> expect{ClockState::Locking, ClockState::Locked, ClockState::Holdover, ClockState::Locked};
  EXPECT_EQ(ev.transitions, expect);
}

TEST(TimingClockModel, HoldoverLimitReturnsToFreeThenCoarseFromMessages) {
  ClockModelConfig cfg;
  cfg.holdover_limit = Duration::from_s(20);
  ClockDiscipline cd(cfg);
  const HostTime h0 = HostTime::from_ns(5000000000);
  const GpsTime g0 = GpsTime::from_ns(1400000000LL * 1000000000LL);
  for (int k = 0; k < 20; ++k) {
    const HostTime h = h0 + Duration::from_s(k);
    cd.on_pps({static_cast<uint64_t>(k), true, PpsClockDomain::Monotonic, h.ns(), h, {}});
    cd.on_time_message(h + Duration::from_ms(150), g0 + Duration::from_s(k), TimeMessageKind::Zda);
    (void)cd.poll(h + Duration::from_ms(200));
  }
  EXPECT_EQ(cd.to_gps(h0 + Duration::from_ms(19500)).state, ClockState::Locked);
  (void)cd.poll(h0 + Duration::from_s(25));
  EXPECT_EQ(cd.status(h0 + Duration::from_s(25)).state, ClockState::Holdover);
  EXPECT_EQ(cd.to_gps(h0 + Duration::from_s(25)).state, ClockState::Holdover);
  (void)cd.poll(h0 + Duration::from_s(45));
  EXPECT_EQ(cd.status(h0 + Duration::from_s(45)).state, ClockState::Free);
  EXPECT_FALSE(cd.to_gps(h0 + Duration::from_s(45)).known());
  // Messages without PPS: COARSE, with the delay spread learned while PPS was there (all 150 ms).
  const HostTime h1 = h0 + Duration::from_s(50);
  cd.on_time_message(h1 + Duration::from_ms(150), g0 + Duration::from_s(50), TimeMessageKind::Zda);
  auto u = cd.poll(h1 + Duration::from_ms(200));
  ASSERT_TRUE(u);
  EXPECT_EQ(u->state, ClockState::Coarse);
  const Stamp s = cd.to_gps(h1 + Duration::from_ms(500));
  EXPECT_EQ(s.state, ClockState::Coarse);
  EXPECT_LE(std::llabs((s.gps - (g0 + Duration::from_ms(50500))).ns()), s.bound.ns());
  EXPECT_GE(s.bound, Duration::from_ms(10));
  EXPECT_LE(s.bound, Duration::from_ms(20));
  // Messages stop: back to FREE.
  (void)cd.poll(h1 + Duration::from_s(10));
  EXPECT_FALSE(cd.to_gps(h1 + Duration::from_s(10)).known());
}

TEST(TimingClockModel, CoarseWithoutAnyPpsUsesConfiguredBound) {
  ClockDiscipline cd;
  const HostTime h0 = HostTime::from_ns(5000000000);
  const GpsTime g0 = GpsTime::from_ns(1400000000LL * 1000000000LL);
  for (int k = 0; k < 5; ++k)
    cd.on_time_message(h0 + Duration::from_s(k) + Duration::from_ms(120), g0 + Duration::from_s(k), TimeMessageKind::Rmc);
  (void)cd.poll(h0 + Duration::from_s(5));
  const Stamp s = cd.to_gps(h0 + Duration::from_s(5));
  EXPECT_EQ(s.state, ClockState::Coarse);
  EXPECT_GE(s.bound, Duration::from_ms(100));
  EXPECT_LE(std::llabs((s.gps - (g0 + Duration::from_s(5))).ns()), s.bound.ns());
}

TEST(TimingClockModel, RealStepIsExplicitNeverSilent) {
  // After lock, the pulses jump by 3 ms for good (e.g. a receiver reset changing its cable delay
  // compensation): rejected first, then a restart with step = true.
  ClockDiscipline cd;
  const HostTime h0 = HostTime::from_ns(5000000000);
  const GpsTime g0 = GpsTime::from_ns(1400000000LL * 1000000000LL);
  int steps = 0;
  GpsTime before_step{};
  for (int k = 0; k < 60; ++k) {
    HostTime h = h0 + Duration::from_s(k);
    if (k >= 30) h += Duration::from_ms(3);
    cd.on_pps({static_cast<uint64_t>(k), true, PpsClockDomain::Monotonic, h.ns(), h, {}});
    cd.on_time_message(h + Duration::from_ms(150), g0 + Duration::from_s(k), TimeMessageKind::Zda);
    if (auto u = cd.poll(h + Duration::from_ms(200))) steps += u->step ? 1 : 0;
    if (k == 29) before_step = cd.to_gps(h0 + Duration::from_s(30)).gps;
  }
  EXPECT_EQ(steps, 1);
  const auto st = cd.status(h0 + Duration::from_s(60));
  EXPECT_EQ(st.steps, 1u);
  EXPECT_GE(st.rejected_hard + st.rejected_mad, 4u);
  // The new model follows the shifted pulses.
  const Stamp s = cd.to_gps(h0 + Duration::from_s(59) + Duration::from_ms(3));
  EXPECT_LE(std::llabs((s.gps - (g0 + Duration::from_s(59))).ns()), 20000);
  EXPECT_NE(before_step, GpsTime{});
}

TEST(TimingClockModel, ClearEdgesAndOutlierPulsesDoNotEnterTheModel) {
  ClockDiscipline cd;
  const HostTime h0 = HostTime::from_ns(5000000000);
  const GpsTime g0 = GpsTime::from_ns(1400000000LL * 1000000000LL);
  for (int k = 0; k < 30; ++k) {
    HostTime h = h0 + Duration::from_s(k);
    if (k == 20) h += Duration::from_us(200);  // latency spike
    cd.on_pps({static_cast<uint64_t>(k), true, PpsClockDomain::Monotonic, h.ns(), h, {}});
    const HostTime c = h + Duration::from_ms(100);
    cd.on_pps({static_cast<uint64_t>(k), false, PpsClockDomain::Monotonic, c.ns(), c, {}});
    cd.on_time_message(h + Duration::from_ms(150), g0 + Duration::from_s(k), TimeMessageKind::Zda);
    (void)cd.poll(h + Duration::from_ms(200));
  }
  const auto st = cd.status(h0 + Duration::from_s(30));
  EXPECT_EQ(st.clear_edges, 30u);
  EXPECT_EQ(st.rejected_mad, 1u);
  EXPECT_EQ(st.accepted, 29u);
  EXPECT_EQ(st.state, ClockState::Locked);
  EXPECT_LT(std::llabs((cd.to_gps(h0 + Duration::from_s(30)).gps - (g0 + Duration::from_s(30))).ns()), 100);
}

TEST(TimingClockModel, ToGpsIsConsistentUnderConcurrentUpdates) {
  // Readers on other threads never see a torn snapshot: every stamp they get lies within its
  // own bound of the truth (the host clock here is exactly GPS + const, so truth is simple).
  ClockDiscipline cd;
  const HostTime h0 = HostTime::from_ns(5000000000);
  const GpsTime g0 = GpsTime::from_ns(1400000000LL * 1000000000LL);
  std::atomic<bool> stop{false};
  std::atomic<int> bad{0}, n{0};
  std::atomic<int64_t> now_ns{h0.ns()};
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r)
    readers.emplace_back([&] {
      while (!stop.load()) {
        const HostTime t = HostTime::from_ns(now_ns.load());
        const Stamp s = cd.to_gps(t);
        if (!s.known()) continue;
        ++n;
        const GpsTime truth = g0 + (t - h0);
        if (std::llabs((s.gps - truth).ns()) > s.bound.ns()) ++bad;
      }
    });
  for (int k = 0; k < 2000; ++k) {
    const HostTime h = h0 + Duration::from_s(k);
    cd.on_pps({static_cast<uint64_t>(k), true, PpsClockDomain::Monotonic, h.ns(), h, {}});
    cd.on_time_message(h + Duration::from_ms(150), g0 + Duration::from_s(k), TimeMessageKind::Zda);
    (void)cd.poll(h + Duration::from_ms(200));
    now_ns.store((h + Duration::from_ms(200)).ns());
    if (k % 16 == 0) std::this_thread::yield();
  }
  while (n.load() < 1000) std::this_thread::yield();
  stop = true;
  for (auto& t : readers) t.join();
  EXPECT_GT(n.load(), 0);
  EXPECT_EQ(bad.load(), 0);
}

TEST(TimingClockModel, WanderingDriftStaysWithinBounds) {
  // A drift random walk of 0.01 ppm/sqrt(s) (a crystal warming up): the bounds must still cover.
  SyntheticConfig sc;
  sc.seed = 7;
  sc.duration = Duration::from_s(600);
  sc.outage_start = Duration::from_s(300);
  sc.drift_wander_ppm = 0.01;
  const SyntheticRun run = make_synthetic_run(sc);
  ASSERT_FALSE(run.second_drift.empty());
  EXPECT_NE(run.second_drift.front(), run.second_drift.back());
  ClockDiscipline cd;
  const LiveEval ev = replay(run, cd);
  EXPECT_LE(rms(ev.locked_err_ns), 5000.0);
  ASSERT_FALSE(std::isnan(ev.holdover30_err_ns));
  EXPECT_LE(std::fabs(ev.holdover30_err_ns), ev.holdover30_bound_ns);
  EXPECT_GE(static_cast<double>(ev.covered), 0.99 * static_cast<double>(ev.known));
  EXPECT_EQ(ev.steps, 0);
}
