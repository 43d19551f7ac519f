// process_throughput:
//  1. epochs per second of forward filter + backward filter + two-filter smoother of the absolute
//     model on one core, on synthetic observations shaped like a real run (ADC epochs at 50 Hz
//     with odometer, cant, gauge, gradient and the wheel curvature, as processing/pipeline feeds
//     them; a GPS epoch every second) — best of 3; then the same with the options that keep
//     only the smoothed x;
//  2. wall time and peak resident memory of `trolley-process run` on the run that
//     `trolley-sim log config/scenarios/long-gps.toml` writes (the simulation is not timed).
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "processing/estimation/absolute_model.hpp"

namespace fs = std::filesystem;
using namespace trolley;

namespace {

std::vector<estimation::EpochObservations> synthetic(size_t n_epochs) {
  std::vector<estimation::EpochObservations> e;
  e.reserve(n_epochs);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  const double v = 1.2, R = 500.0;
  for (size_t i = 0; i < n_epochs; ++i) {
    estimation::EpochObservations o;
    const double t = static_cast<double>(i) * 0.02;
    o.t = GpsTime::from_ns(1400000000LL * 1000000000LL + static_cast<int64_t>(i) * 20000000LL);
    const double l = v * t, phi = l / R;
    o.mask = estimation::kObsOdometer | estimation::kObsCant | estimation::kObsGauge | estimation::kObsGradient |
             estimation::kObsCurvature;
    o.odometer_m = l + 0.002 * g(rng);
    o.beta_rad = 0.05 + 0.0005 * g(rng);
    o.gauge_m = 1.435 + 0.0002 * g(rng);
    o.alpha_rad = 0.002 + 0.001 * g(rng);
    // The wheels' curvature with a wheel-radius bias of 2e-4 /m and the pipeline's sigma (the
    // default MeasurementNoise::curvature_per_m).
    o.kappa_per_m = 1.0 / R + 2e-4 + 2e-4 * g(rng);
    if (i % 50 == 0) {
      o.mask |= estimation::kObsPosition | estimation::kObsHeight;
      o.E_m = 600000 + R * std::sin(phi) + 0.008 * g(rng);
      o.N_m = 200000 + R * (1 - std::cos(phi)) + 0.008 * g(rng);
      o.H_m = 500 + 0.002 * l + 0.02 * g(rng);
      o.var_E_m2 = o.var_N_m2 = 0.008 * 0.008;
      o.var_H_m2 = 0.02 * 0.02;
    }
    e.push_back(o);
  }
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  const bool skip_run = argc > 1 && std::string(argv[1]) == "--skip-run";
  // One core: pin to the current CPU.
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(sched_getcpu(), &set);
  sched_setaffinity(0, sizeof set, &set);

  const size_t n = 540000;  // 3 h at 50 Hz
  const auto epochs = synthetic(n);
  estimation::AbsoluteModelParams p;
  double best = 1e300;
  bool ok = true;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = estimation::smooth(epochs, p);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ok = ok && r.ok;
    best = std::min(best, s);
  }
  std::printf("filter+smoother: %zu epochs in %.3f s = %.0f epochs/s on one core (target >= 1000000)%s\n", n, best,
              static_cast<double>(n) / best, ok ? "" : "  [smoother reported an error]");
  // The same with the options of the pipeline's wrong-fix detection smoothings (processing/pipeline):
  // neither filter's estimates kept, no smoothed sigma. Not the target figure; it shows what the
  // options save (the first touch of the output columns is a good part of the default's time).
  estimation::SmootherOptions lean;
  lean.keep_forward = lean.keep_backward = lean.smoothed_sigma = false;
  double best_lean = 1e300;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = estimation::smooth(epochs, p, lean);
    best_lean = std::min(best_lean, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    ok = ok && r.ok;
  }
  std::printf("filter+smoother, smoothed x only (keep_forward = keep_backward = smoothed_sigma = false): %.3f s = %.0f epochs/s\n",
              best_lean, static_cast<double>(n) / best_lean);
  // Peak resident memory of this process so far: the input epochs plus one smoother run (each
  // repetition's result is freed before the next one starts).
  rusage self{};
  getrusage(RUSAGE_SELF, &self);
  std::printf("filter+smoother: peak RSS of the bench process %.0f MB (input epochs %.0f MB)\n",
              static_cast<double>(self.ru_maxrss) / 1024.0,
              static_cast<double>(n * sizeof(estimation::EpochObservations)) / (1024.0 * 1024.0));

  if (skip_run) return 0;
  const fs::path work = fs::temp_directory_path() / ("trolley-throughput-" + std::to_string(::getpid()));
  fs::create_directories(work);
  const std::string run = (work / "run").string(), out = (work / "out").string();
  const std::string sim = std::string(TROLLEY_SIM_BIN) + " log " + TROLLEY_SOURCE_DIR + "/config/scenarios/long-gps.toml -o " + run + " >/dev/null";
  if (std::system(sim.c_str()) != 0) {
    std::printf("trolley-sim log failed\n");
    return 1;
  }
  uintmax_t bytes = 0;
  for (const auto& f : fs::directory_iterator(run)) bytes += f.is_regular_file() ? f.file_size() : 0;
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    execl(TROLLEY_PROCESS_BIN, "trolley-process", "run", run.c_str(), "-o", out.c_str(), "--quiet", static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("trolley-process run on long-gps (%.1f MB of log): exit %d, wall %.2f s (target <= 10 s), peak RSS %.0f MB (target <= 1024 MB)\n",
              static_cast<double>(bytes) / 1e6, WIFEXITED(status) ? WEXITSTATUS(status) : -1, wall,
              static_cast<double>(ru.ru_maxrss) / 1024.0);
  fs::remove_all(work);
  return 0;
}
