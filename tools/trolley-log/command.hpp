#pragma once
// trolley-log subcommands register themselves: each cmd_<name>.cpp in this folder defines a
// function and one TROLLEY_LOG_COMMAND line; CMakeLists.txt compiles every cmd_*.cpp into the
// program. main.cpp dispatches `trolley-log <name> args...` and builds the top-level --help.
#include <string>
#include <vector>

namespace trolley::logtool {

/// args: everything after the subcommand name. Returns the process exit code.
using CommandFn = int (*)(const std::vector<std::string>& args);

struct Command {
  const char* name;
  const char* summary;  ///< one line for `trolley-log --help`
  CommandFn fn;
};

/// All registered commands, in registration order.
std::vector<Command>& commands();

struct Registrar {
  Registrar(const char* name, const char* summary, CommandFn fn) {
    commands().push_back({name, summary, fn});
  }
};

}  // namespace trolley::logtool

#define TROLLEY_LOG_CONCAT2(a, b) a##b
#define TROLLEY_LOG_CONCAT(a, b) TROLLEY_LOG_CONCAT2(a, b)
#define TROLLEY_LOG_COMMAND(name, summary, fn)                                  \
  static const ::trolley::logtool::Registrar TROLLEY_LOG_CONCAT(trolley_log_reg_, __LINE__)( \
      name, summary, fn)
