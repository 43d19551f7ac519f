// Accuracy of the live clock model and the offline two-sided re-timer on the synthetic scenario
// of issue 4: host clock +35 ppm, 2 us Gaussian PPS jitter, 0.1 % outlier pulses (latency
// spikes 50 us..5 ms), 0.3 % missed pulses, one PPS outage, records at 20 Hz. Prints live and
// offline error RMS and 99th percentile, holdover error after 10/30/60 s (from runs with an
// outage of that length), and the fraction of records whose bound covers the true error; then
// the same with a wandering drift (random walk 0.005 ppm/sqrt(s)), and the cost of to_gps().
// Usage: timing_accuracy [seed] [duration_s]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "timing/clock_model.hpp"
#include "timing/offline.hpp"
#include "timing/synthetic.hpp"

using namespace trolley;
using namespace trolley::timing;

namespace {
struct Figures {
  std::vector<double> live, offline;  // |error| ns, records where the live model is LOCKED
  size_t live_known = 0, live_cov = 0, off_known = 0, off_cov = 0, records = 0;
  std::vector<std::pair<double, double>> holdover;  // (seconds since last pulse, |error| ns)
  std::vector<double> holdover_bound;
};

Figures run_once(const SyntheticConfig& sc) {
  const SyntheticRun run = make_synthetic_run(sc);
  std::vector<OfflinePulse> pulses;
  std::vector<TimeMessageIn> msgs;
  for (const auto& e : run.events) {
    if (e.kind == SyntheticEvent::Pulse) pulses.push_back({e.t, e.edge.source_sequence, true, {}});
    if (e.kind == SyntheticEvent::Message) msgs.push_back(e.message);
  }
  const OfflineTimeline tl = OfflineTimeline::build(pulses, msgs);
  ClockDiscipline cd;
  Figures f;
  HostTime last_pulse;
  for (const auto& e : run.events) {
    if (e.kind == SyntheticEvent::Pulse) {
      cd.on_pps(e.edge);
      last_pulse = e.t;
    }
    if (e.kind == SyntheticEvent::Message) cd.on_time_message(e.message.arrival, e.message.reported, e.message.kind);
    (void)cd.poll(e.t);
    if (e.kind != SyntheticEvent::Record) continue;
    ++f.records;
    const GpsTime truth = run.truth(e.t);
    const Stamp s = cd.to_gps(e.t);
    const auto o = tl.at(e.t);
    if (s.known()) {
      ++f.live_known;
      const double err = std::fabs(static_cast<double>((s.gps - truth).ns()));
      if (err <= static_cast<double>(s.bound.ns())) ++f.live_cov;
      if (s.state == ClockState::Locked && o) {
        f.live.push_back(err);
        f.offline.push_back(std::fabs(static_cast<double>((o->gps - truth).ns())));
      }
      if (s.state == ClockState::Holdover) {
        f.holdover.push_back({(e.t - last_pulse).seconds(), err});
        f.holdover_bound.push_back(static_cast<double>(s.bound.ns()));
      }
    }
    if (o) {
      ++f.off_known;
      if (std::fabs(static_cast<double>((o->gps - truth).ns())) <= static_cast<double>(o->bound.ns())) ++f.off_cov;
    }
  }
  return f;
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}
double p99(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(0.99 * static_cast<double>(v.size() - 1))];
}
}  // namespace

int main(int argc, char** argv) {
  SyntheticConfig sc;
  if (argc > 1) sc.seed = std::strtoull(argv[1], nullptr, 10);
  if (argc > 2) sc.duration = Duration::from_s(std::atoll(argv[2]));
  std::printf("scenario: %.0f s, drift %+.1f ppm, jitter %.1f us, outliers %.2f %%, missed %.2f %%, seed %llu\n",
              sc.duration.seconds(), sc.drift_ppm, sc.jitter_sigma.seconds() * 1e6, sc.outlier_fraction * 100,
              sc.missed_fraction * 100, static_cast<unsigned long long>(sc.seed));
  for (double wander : {0.0, 0.005}) {
    sc.drift_wander_ppm = wander;
    if (wander > 0) std::printf("-- with drift wander %.3f ppm/sqrt(s) (random walk) --\n", wander);
    sc.outage_length = Duration::from_s(30);
    const Figures f = run_once(sc);
    std::printf("live    (LOCKED records, n=%zu): RMS %8.0f ns   p99 %8.0f ns\n", f.live.size(), rms(f.live), p99(f.live));
    std::printf("offline (same records)        : RMS %8.0f ns   p99 %8.0f ns\n", rms(f.offline), p99(f.offline));
    std::printf("bound coverage: live %.4f of %zu records with a time, offline %.4f of %zu (records %zu)\n",
                static_cast<double>(f.live_cov) / static_cast<double>(f.live_known), f.live_known,
                static_cast<double>(f.off_cov) / static_cast<double>(f.off_known), f.off_known, f.records);
    for (int len : {10, 30, 60}) {
      SyntheticConfig h = sc;
      h.outage_length = Duration::from_s(len + 2);  // the pulse after `len` s is missing too
      const Figures g = run_once(h);
      double err = NAN, bound = NAN, at = 0;
      for (size_t i = 0; i < g.holdover.size(); ++i)
        if (g.holdover[i].first >= len && g.holdover[i].first < len + 0.1) {
          err = g.holdover[i].second;
          bound = g.holdover_bound[i];
          at = g.holdover[i].first;
          break;
        }
      std::printf("holdover after %2d s (at %.2f s): |error| %8.0f ns, bound %8.0f ns%s\n", len, at, err, bound,
                  err <= bound ? "" : "  BOUND VIOLATED");
    }
  }
  {
    // Cost of ClockDiscipline::to_gps(), called by the daemon on every record (LOCKED model).
    const SyntheticRun r = make_synthetic_run([] {
      SyntheticConfig c;
      c.duration = Duration::from_s(120);
      c.outage_length = Duration{};
      return c;
    }());
    ClockDiscipline cd;
    for (const auto& e : r.events) {
      if (e.kind == SyntheticEvent::Pulse) cd.on_pps(e.edge);
      if (e.kind == SyntheticEvent::Message) cd.on_time_message(e.message.arrival, e.message.reported, e.message.kind);
      (void)cd.poll(e.t);
    }
    const HostTime t0 = r.events.back().t;
    constexpr int kCalls = 5000000;
    int64_t sink = 0;
    const HostTime a = host_now();
    for (int i = 0; i < kCalls; ++i) sink += cd.to_gps(t0 + Duration::from_ns(i)).gps.ns() & 1;
    const Duration d = host_now() - a;
    std::printf("to_gps: %.1f ns per call (%d calls, checksum %lld)\n", static_cast<double>(d.ns()) / kCalls, kCalls,
                static_cast<long long>(sink));
  }
  return 0;
}
