// trolleyd: the acquisition service. See docs/operator-guide.md and config/trolleyd.example.toml.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "daq/core/config.hpp"
#include "daq/core/daemon.hpp"
#include "daq/core/journal.hpp"
#include "daq/core/registry.hpp"
#include "trolley/version.hpp"

namespace {
constexpr const char* kUsage =
    "usage: trolleyd [--config FILE] [--data-dir DIR] [--socket PATH] [--calibration FILE]\n"
    "       trolleyd --check-config FILE\n"
    "       trolleyd --version | --help\n"
    "\n"
    "  --config FILE        configuration (default /etc/trolley/trolleyd.toml)\n"
    "  --check-config FILE  validate FILE and exit: 0 valid, 1 invalid (errors on stderr)\n"
    "  --data-dir DIR       override logging.data_dir\n"
    "  --socket PATH        override control.socket\n"
    "  --calibration FILE   override daemon.calibration\n"
    "Exit codes: 0 clean shutdown, 1 configuration error, 2 start-up failure, 64 usage.\n";
}

int main(int argc, char** argv) {
  using namespace trolley::daq;
  std::string config_path = "/etc/trolley/trolleyd.toml";
  std::string check, data_dir, socket, calibration;
  std::vector<std::string> args(argv + 1, argv + argc);
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "trolleyd: %s needs a value\n%s", a.c_str(), kUsage);
        std::exit(64);
      }
      out = args[++i];
    };
    if (a == "--config") value(config_path);
    else if (a == "--check-config") value(check);
    else if (a == "--data-dir") value(data_dir);
    else if (a == "--socket") value(socket);
    else if (a == "--calibration") value(calibration);
    else if (a == "--version") {
      std::printf("trolleyd %s\n", trolley::kVersion);
      return 0;
    } else if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else {
      std::fprintf(stderr, "trolleyd: unknown argument %s\n%s", a.c_str(), kUsage);
      return 64;
    }
  }
  std::vector<std::string> errors;
  if (!check.empty()) {
    auto cfg = load_config(check, errors);
    for (const auto& e : errors) std::fprintf(stderr, "%s\n", e.c_str());
    if (!cfg) return 1;
    bool ok = true;
    for (size_t k = 0; k < cfg->sensors.size(); ++k) {
      if (!driver_available(cfg->sensors[k].kind)) {
        std::fprintf(stderr, "%s:%d: sensor[%zu].kind: no %s driver in this build\n", check.c_str(),
                     cfg->sensors[k].line, k, cfg->sensors[k].kind.c_str());
        ok = false;
      }
    }
    if (!ok) return 1;
    std::printf("%s: valid (%zu sensors)\n", check.c_str(), cfg->sensors.size());
    return 0;
  }
  auto cfg = load_config(config_path, errors);
  if (!cfg) {
    for (const auto& e : errors) journal().log(Priority::Error, e);
    return 1;
  }
  if (!data_dir.empty()) cfg->logging.data_dir = data_dir;
  if (!socket.empty()) cfg->control.socket = socket;
  if (!calibration.empty()) cfg->daemon.calibration = calibration;
  Daemon::prepare_signals();
  Daemon d(std::move(*cfg));
  std::string error;
  if (!d.open(error)) {
    journal().log(Priority::Error, config_path + ": " + error);
    return 2;
  }
  return d.run();
}
