// trolley-sim: the simulated trolley.
//   trolley-sim truth SCENARIO -o truth.csv [--seed N] [--design FILE]
//   trolley-sim log SCENARIO -o RUN_DIR [--seed N]
//   trolley-sim calibration SCENARIO [--seed N] [-o FILE]
//   trolley-sim devices SCENARIO [--seed N] [device options]
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <stop_token>
#include <string>
#include <vector>

#include "tools/trolley-sim/model/logsynth.hpp"
#include "tools/trolley-sim/model/scenario.hpp"
#include "tools/trolley-sim/model/trolley_params.hpp"
#include "tools/trolley-sim/model/truth.hpp"
#ifdef TROLLEY_SIM_HAVE_DEVICES
#include "tools/trolley-sim/devices/devices.hpp"
#endif

namespace {

const char* kUsage =
    "usage: trolley-sim COMMAND SCENARIO [options]\n"
    "  truth SCENARIO -o truth.csv [--seed N] [--design FILE]   ground truth at the truth rate\n"
    "  log SCENARIO -o RUN_DIR [--seed N]                        synthesise a trolleyd run\n"
    "  calibration SCENARIO [--seed N] [-o FILE]                 print the calibration.toml\n"
    "  devices SCENARIO [--seed N] [device options]              emulate the hardware live\n"
    "Scenario keys: config/scenarios/README.md. Seed default 1.\n";

int usage_error(const std::string& msg) {
  std::fprintf(stderr, "trolley-sim: %s\n%s", msg.c_str(), kUsage);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace trolley::sim;
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string cmd = argv[1];
  if (argc < 3) return usage_error(cmd + ": missing SCENARIO");
  const std::string scenario_path = argv[2];
  uint64_t seed = 1;
  std::string out, design;
  std::vector<std::string> rest;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> std::optional<std::string> {
      if (i + 1 >= argc) return std::nullopt;
      (void)name;
      return std::string(argv[++i]);
    };
    if (a == "-o" || a == "--output") {
      auto v = value("-o");
      if (!v) return usage_error(a + ": missing value");
      out = *v;
    } else if (a == "--seed") {
      auto v = value("--seed");
      char* end = nullptr;
      if (!v || v->empty()) return usage_error("--seed: missing value");
      seed = std::strtoull(v->c_str(), &end, 10);
      if (*end != '\0') return usage_error("--seed: not an unsigned integer: " + *v);
    } else if (a == "--design") {
      auto v = value("--design");
      if (!v) return usage_error("--design: missing value");
      design = *v;
    } else {
      rest.push_back(a);
    }
  }
  if (cmd != "devices" && !rest.empty()) return usage_error(cmd + ": unknown argument " + rest.front());

  std::string error;
  auto sc = load_scenario(scenario_path, error);
  if (!sc) {
    std::fprintf(stderr, "trolley-sim: %s\n", error.c_str());
    return 1;
  }

  if (cmd == "truth") {
    if (out.empty()) return usage_error("truth: -o FILE is required");
    std::ofstream f(out, std::ios::binary);
    if (!f) {
      std::fprintf(stderr, "trolley-sim: %s: cannot create\n", out.c_str());
      return 1;
    }
    if (!write_truth_csv(*sc, seed, f, error)) {
      std::fprintf(stderr, "trolley-sim: %s: %s\n", out.c_str(), error.c_str());
      return 1;
    }
    const std::string dpath = design.empty() ? out + ".design.toml" : design;
    std::ofstream d(dpath, std::ios::binary);
    d << design_toml(*sc);
    if (!d) {
      std::fprintf(stderr, "trolley-sim: %s: cannot write\n", dpath.c_str());
      return 1;
    }
    return 0;
  }
  if (cmd == "log") {
    if (out.empty()) return usage_error("log: -o RUN_DIR is required");
    LogStats st;
    if (!synthesize_log(*sc, seed, out, st, error)) {
      std::fprintf(stderr, "trolley-sim: %s\n", error.c_str());
      return 1;
    }
    std::fprintf(stderr, "trolley-sim: %s: %llu records, %llu bytes, %.1f s simulated in %.2f s (%.0fx real time)\n",
                 out.c_str(), static_cast<unsigned long long>(st.records),
                 static_cast<unsigned long long>(st.bytes), st.simulated_s, st.wall_s,
                 st.wall_s > 0 ? st.simulated_s / st.wall_s : 0.0);
    return 0;
  }
  if (cmd == "calibration") {
    const std::string text = calibration_toml(*sc, seed);
    if (out.empty()) {
      std::fwrite(text.data(), 1, text.size(), stdout);
      return 0;
    }
    std::ofstream f(out, std::ios::binary);
    f << text;
    if (!f) {
      std::fprintf(stderr, "trolley-sim: %s: cannot write\n", out.c_str());
      return 1;
    }
    return 0;
  }
  if (cmd == "devices") {
#ifdef TROLLEY_SIM_HAVE_DEVICES
    devices::DevicesOptions opts = devices::options_from_scenario(*sc);
    if (!devices::parse_devices_args(rest, opts, error)) return usage_error("devices: " + error);
    std::stop_source stop;
    return devices::run_devices(*sc, seed, opts, stop.get_token());
#else
    std::fprintf(stderr, "trolley-sim: devices: this build has no device emulation (tools/trolley-sim/devices)\n");
    return 1;
#endif
  }
  return usage_error("unknown command " + cmd);
}
