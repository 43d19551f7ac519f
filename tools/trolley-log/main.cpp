// trolley-log: dispatches to the registered subcommands (see command.hpp).
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "tools/trolley-log/command.hpp"

namespace trolley::logtool {
std::vector<Command>& commands() {
  static std::vector<Command> all;
  return all;
}
}  // namespace trolley::logtool

int main(int argc, char** argv) {
  using trolley::logtool::commands;
  auto usage = [](FILE* f) {
    std::fprintf(f, "usage: trolley-log <command> [args...]\n       trolley-log <command> --help\n\ncommands:\n");
    for (const auto& c : commands()) std::fprintf(f, "  %-10s %s\n", c.name, c.summary);
  };
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  if (!std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
    usage(stdout);
    return 0;
  }
  for (const auto& c : commands()) {
    if (std::strcmp(c.name, argv[1]) == 0) return c.fn(std::vector<std::string>(argv + 2, argv + argc));
  }
  std::fprintf(stderr, "trolley-log: unknown command '%s'\n", argv[1]);
  usage(stderr);
  return 2;
}
