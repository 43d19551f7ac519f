// trolley-log: dispatches to the registered subcommands (see command.hpp).
#include <string>
#include <utility>
#include <vector>

#include "tools/trolley-log/command.hpp"

namespace trolley::logtool {
std::vector<Command>& commands() {
  static std::vector<Command> all;
  return all;
}
}  // namespace trolley::logtool

int main(int argc, char** argv) {
  using namespace trolley;
  CLI::App app("Inspects, verifies and exports trolleyd run directories (docs/log-format.md).", "trolley-log");
  cli::setup(app);
  app.require_subcommand(1);
  std::vector<std::pair<CLI::App*, logtool::CommandRun>> subs;
  for (const auto& c : logtool::commands()) {
    CLI::App* sub = app.add_subcommand(c.name, c.summary);
    subs.emplace_back(sub, c.setup(*sub));
  }
  if (const auto rc = cli::parse(app, argc, argv)) return *rc;
  for (const auto& [sub, run] : subs)
    if (sub->parsed()) return run();
  return cli::kUsageError;  // not reached: parse() requires one subcommand
}
