// Pairing pulses with GPS seconds: synthetic pulses and messages with known truth.
#include <gtest/gtest.h>

#include "timing/pairing.hpp"
#include "timing/utc.hpp"

using namespace trolley;
using namespace trolley::timing;

namespace {
constexpr int64_t kS = 1000000000;
constexpr int64_t kMs = 1000000;
const HostTime kH0 = HostTime::from_ns(1000 * kS);
const GpsTime kG0 = GpsTime::from_ns(1400000000 * kS);
HostTime pulse(int k) { return kH0 + Duration::from_s(k); }
TimeMessageIn msg(int k_pulse, int64_t delay_ms, int second_offset = 0) {
  return {pulse(k_pulse) + Duration::from_ms(delay_ms), kG0 + Duration::from_s(k_pulse + second_offset),
          TimeMessageKind::Rmc};
}
size_t idx(PairReject r) { return static_cast<size_t>(r); }
}  // namespace

TEST(TimingPairing, Delay950PairsWith960WindowRejectedWith900) {
  for (int64_t window_ms : {960, 900}) {
    PairingConfig cfg;
    cfg.window_max = Duration::from_ms(window_ms);
    PulsePairing p(cfg);
    int paired = 0;
    for (int k = 0; k < 10; ++k) {
      p.on_pulse(pulse(k), static_cast<uint64_t>(k));
      const auto r = p.on_message(msg(k, 950));
      if (r.pair) {
        ++paired;
        EXPECT_EQ(r.pair->gps, kG0 + Duration::from_s(k));  // the right second, not its neighbour
        EXPECT_EQ(r.pair->t_host, pulse(k));
        EXPECT_EQ(r.pair->delay, Duration::from_ms(950));
      }
    }
    if (window_ms == 960) {
      EXPECT_EQ(paired, 10);
      EXPECT_EQ(p.stats().rejected_total(), 0u);
      EXPECT_NEAR(p.stats().delays.mean_ms, 950.0, 1e-6);
      EXPECT_EQ(p.stats().delays.bins[95], 10u);
    } else {
      EXPECT_EQ(paired, 0);
      p.on_pulse(pulse(10));  // settles the last message
      EXPECT_EQ(p.stats().rejected_total(), 10u);
    }
  }
}

TEST(TimingPairing, MessageBeforePulseIsRejectedAndReported) {
  // The receiver sends second S 30 ms before pulse S: 970 ms after pulse S-1.
  PulsePairing p;
  p.on_pulse(pulse(0));
  for (int k = 1; k <= 5; ++k) {
    const auto r = p.on_message({pulse(k) - Duration::from_ms(30), kG0 + Duration::from_s(k), TimeMessageKind::Zda});
    EXPECT_FALSE(r.pair);
    p.on_pulse(pulse(k));
  }
  EXPECT_EQ(p.stats().paired, 0u);
  EXPECT_EQ(p.stats().rejected[idx(PairReject::BeforePulse)], 5u);
  EXPECT_EQ(p.stats().rejected_total(), 5u);
}

TEST(TimingPairing, NearEdgeMissingDoubleFractional) {
  PulsePairing p;  // 20..900 ms, guard 5 ms
  p.on_pulse(pulse(0));
  EXPECT_TRUE(p.on_message(msg(0, 300)).pair);
  p.on_pulse(pulse(1));
  EXPECT_EQ(p.on_message(msg(1, 897)).reject, PairReject::NearEdge);
  p.on_pulse(pulse(2));
  EXPECT_EQ(p.on_message(msg(2, 22)).reject, PairReject::NearEdge);
  // Pulse 3 missing: its message finds pulse 2 at 1.3 s -> outside; no pulse 4 follows soon.
  EXPECT_FALSE(p.on_message(msg(3, 300)).pair);
  // Double pulse: a spurious edge 100 ms after pulse 4.
  p.on_pulse(pulse(4));
  p.on_pulse(pulse(4) + Duration::from_ms(100));
  EXPECT_EQ(p.on_message(msg(4, 300)).reject, PairReject::DoublePulse);
  p.on_pulse(pulse(5));
  TimeMessageIn frac = msg(5, 300);
  frac.reported += Duration::from_ms(100);
  EXPECT_EQ(p.on_message(frac).reject, PairReject::Fractional);
  auto r = p.on_message(msg(5, 310));
  ASSERT_TRUE(r.pair);
  // A second sentence for the same pulse confirms; one with another second is rejected.
  EXPECT_TRUE(p.on_message(msg(5, 320)).confirmation);
  EXPECT_EQ(p.on_message(msg(5, 330, +1)).reject, PairReject::WrongSecond);
  p.on_pulse(pulse(6));
  const auto& s = p.stats();
  EXPECT_EQ(s.rejected[idx(PairReject::NearEdge)], 2u);
  EXPECT_EQ(s.rejected[idx(PairReject::OutsideWindow)], 1u);
  EXPECT_EQ(s.rejected[idx(PairReject::DoublePulse)], 1u);
  EXPECT_EQ(s.rejected[idx(PairReject::Fractional)], 1u);
  EXPECT_EQ(s.rejected[idx(PairReject::WrongSecond)], 1u);
  EXPECT_EQ(s.paired, 2u);
  EXPECT_EQ(s.confirmations, 1u);
  EXPECT_EQ(s.skipped_seconds, 4u);  // seconds 1..4 between the pairs at 0 and 5
}

TEST(TimingPairing, WrongSecondRejectedThenResyncReportedAsStep) {
  PulsePairing p;  // resync after 3 consistent pairs
  for (int k = 0; k < 5; ++k) {
    p.on_pulse(pulse(k));
    ASSERT_TRUE(p.on_message(msg(k, 200)).pair);
  }
  // One wrong second: rejected, the next correct one pairs normally.
  p.on_pulse(pulse(5));
  EXPECT_EQ(p.on_message(msg(5, 200, +1)).reject, PairReject::WrongSecond);
  p.on_pulse(pulse(6));
  EXPECT_TRUE(p.on_message(msg(6, 200)).pair);
  // The receiver's seconds jump by +2 for good: 2 rejections, then accepted with a step flag.
  int steps = 0;
  for (int k = 7; k < 12; ++k) {
    p.on_pulse(pulse(k));
    const auto r = p.on_message(msg(k, 200, +2));
    if (k < 9) {
      EXPECT_EQ(r.reject, PairReject::WrongSecond) << k;
    } else {
      ASSERT_TRUE(r.pair) << k;
      EXPECT_EQ(r.pair->gps, kG0 + Duration::from_s(k + 2));
      steps += r.pair->second_step ? 1 : 0;
    }
  }
  EXPECT_EQ(steps, 1);
  EXPECT_EQ(p.stats().second_steps, 1u);
  EXPECT_EQ(p.stats().rejected[idx(PairReject::WrongSecond)], 3u);
}

TEST(TimingPairing, AcrossLeapSecondAndWeekRollover) {
  // Messages carry GPS time converted from UTC by the leap table: across the 2016-12-31 leap
  // second UTC shows 23:59:59, 23:59:60, 00:00:00, and GPS steps by exactly one each pulse.
  PulsePairing p;
  const char* utc[] = {"235958", "235959", "235960", "000000", "000001"};
  const char* date[] = {"311216", "311216", "311216", "010117", "010117"};
  const GpsTime ref = gps_from_utc({2016, 12, 1, 0, 0, 0}).value();
  for (int k = 0; k < 5; ++k) {
    p.on_pulse(pulse(k));
    const auto g = gps_from_nmea(utc[k], date[k], nullptr, ref);
    ASSERT_TRUE(g) << k;
    const auto r = p.on_message({pulse(k) + Duration::from_ms(250), *g, TimeMessageKind::Rmc});
    EXPECT_TRUE(r.pair) << k << " " << pair_reject_name(r.reject);
  }
  EXPECT_EQ(p.stats().paired, 5u);
  // Across the 2019 week rollover from a receiver with the 10-bit week bug (dates 1024 weeks
  // early): the guard restores the date, pairing sees consecutive seconds.
  PulsePairing q;
  const GpsTime ref19 = gps_from_utc({2019, 1, 1, 0, 0, 0}).value();
  const char* t19[] = {"235940", "235941", "235942", "235943"};
  for (int k = 0; k < 4; ++k) {
    q.on_pulse(pulse(k));
    NmeaTimeInfo info{};
    const auto g = gps_from_nmea(t19[k], "210899", &info, ref19);  // 1999-08-21 + 1024 weeks = 2019-04-06
    ASSERT_TRUE(g);
    EXPECT_EQ(info.rollover_weeks_added, 1024);
    EXPECT_TRUE(q.on_message({pulse(k) + Duration::from_ms(250), *g, TimeMessageKind::Rmc}).pair);
    EXPECT_EQ(gps_week_tow(*g).week, k < 2 ? 2047 : 2048);
  }
  EXPECT_EQ(q.stats().paired, 4u);
}
