#pragma once
// trolley-log subcommands register themselves: each cmd_<name>.cpp in this folder defines a
// setup function and one TROLLEY_LOG_COMMAND line; CMakeLists.txt compiles every cmd_*.cpp into
// the program. main.cpp makes each a CLI11 subcommand (cli/cli.hpp: consistent --help, a usage
// error exits 2 with the reason) and runs the one given.
#include <functional>
#include <string>
#include <vector>

#include "config/cli/cli.hpp"

namespace trolley::logtool {

/// Runs a parsed subcommand; returns the process exit code.
using CommandRun = std::function<int()>;
/// Declares the subcommand's arguments on `app` (bound to state the returned run owns).
using CommandSetup = CommandRun (*)(CLI::App& app);

struct Command {
  const char* name;
  const char* summary;  ///< one line for `trolley-log --help`
  CommandSetup setup;
};

/// The run directory every run-reading subcommand takes as its one positional argument.
inline CLI::Option* add_run_argument(CLI::App& app, std::string& run) {
  return app.add_option("RUN", run, "run directory")->required()->type_name("DIR");
}

/// All registered commands, in registration order.
std::vector<Command>& commands();

struct Registrar {
  Registrar(const char* name, const char* summary, CommandSetup setup) {
    commands().push_back({name, summary, setup});
  }
};

}  // namespace trolley::logtool

#define TROLLEY_LOG_CONCAT2(a, b) a##b
#define TROLLEY_LOG_CONCAT(a, b) TROLLEY_LOG_CONCAT2(a, b)
#define TROLLEY_LOG_COMMAND(name, summary, setup)                                  \
  static const ::trolley::logtool::Registrar TROLLEY_LOG_CONCAT(trolley_log_reg_, __LINE__)( \
      name, summary, setup)
