// trolleyd: the acquisition service. See docs/operator-guide.md and config/trolleyd.example.toml.
#include <cstdio>
#include <string>
#include <vector>

#include "config/cli/cli.hpp"
#include "daq/core/config.hpp"
#include "daq/core/daemon.hpp"
#include "daq/core/journal.hpp"
#include "drivers/kinds/kinds.hpp"
#include "trolley/version.hpp"

namespace {
// Exit codes (docs/operator-guide.md).
constexpr int kExitConfig = 1;    // configuration invalid
// 2: bad command line (the reason on stderr), trolley::cli::kUsageError as in every program
constexpr int kExitStartup = 3;   // valid configuration, but the daemon cannot run
}  // namespace

int main(int argc, char** argv) {
  using namespace trolley::daq;
  std::string config_path = "/etc/trolley/trolleyd.toml";
  std::string check, data_dir, socket, calibration;
  bool list_kinds = false;
  CLI::App app{"trolleyd: the trolley's acquisition service (drivers, clock model, recording, control socket).\n"
               "Exit codes: 0 clean shutdown or check passed, 1 configuration error, 2 usage error, "
               "3 start-up failure.",
               "trolleyd"};
  trolley::cli::setup(app);
  app.option_defaults()->always_capture_default();
  app.add_option("--config", config_path, "configuration file")->type_name("FILE");
  app.add_option("--check-config", check, "validate FILE and exit: 0 valid, 1 invalid (errors on stderr)")
      ->type_name("FILE");
  app.add_flag("--list-kinds", list_kinds, "list every sensor kind with its keys and exit");
  app.add_option("--data-dir", data_dir, "override logging.data_dir")->type_name("DIR");
  app.add_option("--socket", socket, "override control.socket")->type_name("PATH");
  app.add_option("--calibration", calibration, "override daemon.calibration")->type_name("FILE");
  trolley::cli::add_version(app, trolley::kVersion);
  if (const auto rc = trolley::cli::parse(app, argc, argv)) return *rc;

  if (list_kinds) {
    std::fputs(trolley::drivers::describe_kinds().c_str(), stdout);
    return 0;
  }
  std::vector<std::string> errors;
  if (!check.empty()) {
    auto cfg = load_config(check, errors);
    for (const auto& e : errors) std::fprintf(stderr, "%s\n", e.c_str());
    if (!cfg) return kExitConfig;
    std::printf("%s: valid (%zu sensors)\n", check.c_str(), cfg->sensors.size());
    return 0;
  }
  auto cfg = load_config(config_path, errors);
  if (!cfg) {
    for (const auto& e : errors) journal().log(Priority::Error, e);
    return kExitConfig;
  }
  if (!data_dir.empty()) cfg->logging.data_dir = data_dir;
  if (!socket.empty()) cfg->control.socket = socket;
  if (!calibration.empty()) cfg->daemon.calibration = calibration;
  Daemon::prepare_signals();
  Daemon d(std::move(*cfg));
  std::string error;
  if (!d.open(error)) {
    journal().log(Priority::Error, config_path + ": " + error);
    return kExitStartup;
  }
  return d.run();
}
